"""Circular buffer of past policy samples for the discriminator.

Training D only on the latest rollout lets it chase the current policy; sampling from a window
of past policies (AMP, IsaacGymEnvs amp_replay_buffer) keeps it from forgetting earlier modes.
"""

from __future__ import annotations

import torch
from torch import Tensor


class ReplayBuffer:
    def __init__(
        self,
        dim: int,
        capacity: int,
        device: torch.device | str = "cpu",
        dtype: torch.dtype = torch.float32,
    ) -> None:
        if capacity <= 0:
            raise ValueError(f"replay capacity must be positive, got {capacity}")
        self.dim = dim
        self.capacity = capacity
        self.device = torch.device(device)
        self._data = torch.zeros(capacity, dim, device=self.device, dtype=dtype)
        self._ptr = 0  # next row to write
        self._count = 0  # filled rows, saturates at capacity

    def __len__(self) -> int:
        return self._count

    def insert(self, x: Tensor) -> None:
        """Append rows of x (B, dim), overwriting the oldest rows once full."""
        if x.ndim != 2 or x.shape[1] != self.dim:
            raise ValueError(f"expected (B, {self.dim}) samples, got {tuple(x.shape)}")
        x = x.detach().to(self._data)
        if x.shape[0] > self.capacity:  # only the newest rows would survive anyway
            x = x[-self.capacity :]
        n = x.shape[0]
        first = min(n, self.capacity - self._ptr)
        self._data[self._ptr : self._ptr + first] = x[:first]
        self._data[: n - first] = x[first:]
        self._ptr = (self._ptr + n) % self.capacity
        self._count = min(self._count + n, self.capacity)

    def sample(self, n: int, generator: torch.Generator | None = None) -> Tensor:
        """n rows drawn uniformly with replacement."""
        if self._count == 0:
            raise RuntimeError("cannot sample from an empty replay buffer")
        gen_device = generator.device if generator is not None else torch.device("cpu")
        idx = torch.randint(self._count, (n,), generator=generator, device=gen_device)
        return self._data[idx.to(self.device)]

    def state_dict(self) -> dict:
        """Pointer, count and the filled rows."""
        return {"ptr": self._ptr, "count": self._count, "capacity": self.capacity,
                "data": self._data[: self._count].clone()}

    def load_state_dict(self, state: dict) -> None:
        if state["capacity"] != self.capacity:
            raise ValueError(
                f"replay capacity mismatch: checkpoint {state['capacity']}, buffer {self.capacity}"
            )
        self._data.zero_()
        data = state["data"]
        self._data[: data.shape[0]] = data.to(self._data)
        self._ptr, self._count = int(state["ptr"]), int(state["count"])
