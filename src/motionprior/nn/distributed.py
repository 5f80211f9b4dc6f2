"""Data parallelism over torch.distributed ranks (`torchrun`): gloo on CPU, NCCL on GPU.

Each rank runs its own worlds; the learners stay identical because every update sees the
same averaged gradients and the same global statistics. Gradients are averaged with one flat
all-reduce per parameter list after `backward` (as rsl_rl's multi-GPU PPO does): our networks
are called through methods other than `forward`, which DistributedDataParallel's hooks would
not see. Every function is the identity on a single process, so one code path serves both.
"""

from __future__ import annotations

import os
from collections.abc import Iterable

import torch
import torch.distributed as dist


def active() -> bool:
    return dist.is_available() and dist.is_initialized()


def world_size() -> int:
    return dist.get_world_size() if active() else 1


def rank() -> int:
    return dist.get_rank() if active() else 0


def local_world_size() -> int:
    """Ranks on this machine (torchrun's LOCAL_WORLD_SIZE), to split its cores."""
    return int(os.environ.get("LOCAL_WORLD_SIZE", "1")) if active() else 1


def init_from_env(device: str) -> bool:
    """Join the process group torchrun describes (WORLD_SIZE > 1 in the environment); returns
    whether one was joined. gloo for CPU tensors, NCCL for CUDA."""
    if active() or int(os.environ.get("WORLD_SIZE", "1")) <= 1:
        return active()
    cuda = torch.device(device).type == "cuda"
    if cuda:
        torch.cuda.set_device(int(os.environ.get("LOCAL_RANK", "0")))
    dist.init_process_group("nccl" if cuda else "gloo")
    return True


def backend() -> str | None:
    return str(dist.get_backend()) if active() else None


def average_gradients(params: Iterable[torch.nn.Parameter]) -> None:
    """Replace each gradient by its mean over ranks (one all-reduce of the flattened grads)."""
    if not active():
        return
    grads = [p.grad for p in params if p.grad is not None]
    if not grads:
        return
    flat = torch.cat([g.reshape(-1) for g in grads])
    dist.all_reduce(flat)
    flat /= world_size()
    offset = 0
    for g in grads:
        g.copy_(flat[offset:offset + g.numel()].view_as(g))
        offset += g.numel()


def all_sum(x: torch.Tensor) -> torch.Tensor:
    """Sum over ranks (a new tensor; `x` itself is left alone)."""
    if not active():
        return x
    x = x.clone()
    dist.all_reduce(x)
    return x


def all_mean(x: torch.Tensor) -> torch.Tensor:
    """Mean over ranks of equally weighted values."""
    return all_sum(x) / world_size() if active() else x


def _pooled(x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Row count, per-column mean and sum of squared deviations of every rank's rows
    together, in float64 (two passes, as `Tensor.var`)."""
    n = all_sum(torch.tensor(float(x.shape[0]), dtype=torch.float64, device=x.device))
    mean = all_sum(x.sum(0, dtype=torch.float64)) / n
    return n, mean, all_sum((x.double() - mean).square().sum(0))


def moments(x: torch.Tensor) -> tuple[int, torch.Tensor, torch.Tensor]:
    """Row count, per-column mean and biased variance of the rows of `x` on all ranks."""
    if not active():
        return x.shape[0], x.mean(0), x.var(0, unbiased=False)
    n, mean, m2 = _pooled(x)
    return int(n.item()), mean.to(x.dtype), (m2 / n).to(x.dtype)


def mean_std(x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-column mean and unbiased std of the rows of `x` (B, C) on all ranks together: what
    one process holding every rank's rows would compute."""
    if not active():
        return x.mean(0), x.std(0)
    n, mean, m2 = _pooled(x)
    return mean.to(x.dtype), (m2 / (n - 1)).sqrt().to(x.dtype)


def broadcast_module(module: torch.nn.Module) -> None:
    """Copy rank 0's parameters and buffers to every rank."""
    if not active():
        return
    for t in [*module.parameters(), *module.buffers()]:
        dist.broadcast(t.data, src=0)


def gather_to_rank0(obj: object) -> list[object] | None:
    """Every rank's `obj` on rank 0 (in rank order), None on the others."""
    if not active():
        return [obj]
    out: list[object] | None = [None] * world_size() if rank() == 0 else None
    dist.gather_object(obj, out, dst=0)
    return out


def agree(flag: bool) -> bool:
    """True on every rank when it is true on any (a stop decided by rank 0 reaches all)."""
    if not active():
        return flag
    return bool(all_sum(torch.tensor(float(flag))).item() > 0)
