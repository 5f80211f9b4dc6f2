"""Running mean/variance observation normaliser."""

from __future__ import annotations

import torch
from torch import nn

from motionprior.nn import distributed


def _pooled_batch(x: torch.Tensor, shape: tuple[int, ...], device: torch.device
                  ) -> tuple[int, torch.Tensor, torch.Tensor] | None:
    """Row count, per-column mean and biased variance (float64) of a batch of shape
    ``(..., *shape)`` over every rank's rows; None when there are no rows."""
    x = x.reshape(-1, *shape).to(device, torch.float64)
    if x.shape[0] == 0 and not distributed.active():  # (an empty var() warns)
        return None
    n, mean, var = distributed.moments(x)  # every rank's rows together
    return (n, mean, var) if n else None


class RunningNorm(nn.Module):
    """Normalises inputs with running statistics: ``clip((x - mean) / sqrt(var + eps))``.

    Statistics are float64 buffers (so ``state_dict`` carries them and long runs do not lose
    precision) merged batch by batch with Chan et al.'s parallel update. ``update`` is explicit:
    calling the module never changes the statistics, so the caller decides when they move.
    Set ``frozen = True`` to make ``update`` a no-op (evaluation, fine-tuning). Under
    torch.distributed the batch is every rank's rows together, so all ranks stay identical.
    """

    mean: torch.Tensor
    var: torch.Tensor
    count: torch.Tensor

    def __init__(self, shape: int | tuple[int, ...], clip: float = 5.0, eps: float = 1e-8):
        super().__init__()
        shape = (shape,) if isinstance(shape, int) else tuple(shape)
        self.shape = shape
        self.clip = clip
        self.eps = eps
        self.frozen = False
        # Start at mean 0 / var 1 so an un-updated normaliser is the identity (up to the clip).
        self.register_buffer("mean", torch.zeros(shape, dtype=torch.float64))
        self.register_buffer("var", torch.ones(shape, dtype=torch.float64))
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        """Merge a batch ``x`` of shape ``(..., *shape)`` into the running statistics."""
        batch = None if self.frozen else _pooled_batch(x, self.shape, self.mean.device)
        if batch is None:
            return
        n, batch_mean, batch_var = batch
        total = self.count + n
        delta = batch_mean - self.mean
        # Chan et al.: combine the sums of squared deviations M2 = var * count of both parts.
        m2 = self.var * self.count + batch_var * n + delta.square() * (self.count * n / total)
        self.mean += delta * (n / total)
        self.var.copy_(m2 / total)
        self.count.copy_(total)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        mean = self.mean.to(x.dtype)
        std = torch.sqrt(self.var + self.eps).to(x.dtype)
        return ((x - mean) / std).clamp(-self.clip, self.clip)

    def extra_repr(self) -> str:
        return f"shape={self.shape}, clip={self.clip}"


class MeanAbsNorm(nn.Module):
    """Scales each dimension by its running mean absolute value: ``x / max(mean|x|, floor)``,
    clipped to +- `clip`. ADD's normaliser of differences (MimicKit's `DiffNormalizer`): a
    difference has no useful mean to subtract, and zero must stay exactly zero, the one
    point the discriminator calls real. ``update`` is explicit, as in `RunningNorm`."""

    mean_abs: torch.Tensor
    count: torch.Tensor

    def __init__(self, shape: int | tuple[int, ...], clip: float = float("inf"),
                 floor: float = 1e-4):
        super().__init__()
        shape = (shape,) if isinstance(shape, int) else tuple(shape)
        self.shape, self.clip, self.floor = shape, clip, floor
        self.frozen = False
        # start at 1 so that an un-updated normaliser is the identity
        self.register_buffer("mean_abs", torch.ones(shape, dtype=torch.float64))
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        """Merge the mean |x| of a batch of shape ``(..., *shape)`` (every rank's rows)."""
        batch = None if self.frozen else _pooled_batch(x.abs(), self.shape,
                                                       self.mean_abs.device)
        if batch is None:
            return
        n, batch_mean, _ = batch
        total = self.count + n  # (the first batch replaces the identity's ones)
        self.mean_abs += (batch_mean - self.mean_abs) * (n / total)
        self.count.copy_(total)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        scale = self.mean_abs.clamp_min(self.floor).to(x.dtype)
        return (x / scale).clamp(-self.clip, self.clip)

    def extra_repr(self) -> str:
        return f"shape={self.shape}, clip={self.clip}"
