"""How fast the PPO update could be here: its matrix-multiply work against the rate this
machine reaches on one large matmul, and the training / physics ratio that rate would give
with every other stage as measured. It tells a slow implementation from a compute bound."""

from __future__ import annotations

import time

import torch
from torch import nn


def linear_macs(module: nn.Module) -> int:
    """Multiply-adds per sample of one forward pass through the module's linear layers."""
    return sum(m.in_features * m.out_features for m in module.modules()
               if isinstance(m, nn.Linear))


def update_flop(trainer) -> float:
    """Matmul FLOP of one PPO update: actor and critic, forward (2 per multiply-add) and
    backward (twice the forward: gradients of the weights and of the inputs), over every
    sample of the rollout in every epoch. It counts the first layer's input gradient, which
    backward skips (a slight overstatement), and leaves out elementwise work and the
    optimiser, which are not matmuls."""
    policy = trainer.ppo.policy
    macs = linear_macs(policy.actor) + linear_macs(policy.critic)
    samples = trainer.cfg.num_steps * trainer.env.num_envs
    return 6.0 * macs * samples * trainer.cfg.ppo.num_epochs


def matmul_rate(device: torch.device, n: int = 2048, repeats: int = 10) -> float:
    """FLOP/s of an n x n float32 matmul on `device`, after two untimed ones."""
    a, b = torch.randn(n, n, device=device), torch.randn(n, n, device=device)
    for _ in range(2):
        a @ b
    sync = torch.cuda.synchronize if device.type == "cuda" else (lambda: None)
    sync()
    tic = time.perf_counter()
    for _ in range(repeats):
        a @ b
    sync()
    return 2.0 * n**3 * repeats / (time.perf_counter() - tic)


def ratio_if(ratio: float, spent: dict[str, float], update_s: float) -> float:
    """The measured training / physics `ratio` scaled to an iteration whose PPO update took
    `update_s`, every other stage as measured (`spent`: seconds per iteration per stage)."""
    total = sum(spent.values())
    return ratio * total / (total - spent["ppo"] + update_s)


def update_bound(trainer, spent: dict[str, float], ratio: float) -> dict[str, float]:
    """The update's matmul FLOP per iteration, its achieved FLOP/s, the matmul rate here, the
    update's time at that rate, and the ratio with the update at that rate and with no update
    at all (`ratio_if`)."""
    flop, rate = update_flop(trainer), matmul_rate(trainer.device)
    return {"update_flop": flop, "update_flops": flop / spent["ppo"], "matmul_flops": rate,
            "update_s_at_matmul_rate": flop / rate,
            "ratio_at_matmul_rate": ratio_if(ratio, spent, flop / rate),
            "ratio_without_update": ratio_if(ratio, spent, 0.0)}


def bound_line(b: dict[str, float]) -> str:
    return (f"  PPO update            {b['update_flop'] / 1e9:.1f} GFLOP of matmuls per "
            f"iteration at {b['update_flops'] / 1e9:.0f} GFLOP/s (a 2048² matmul here: "
            f"{b['matmul_flops'] / 1e9:.0f} GFLOP/s); at that rate it would take "
            f"{1000 * b['update_s_at_matmul_rate']:.0f} ms and the ratio be "
            f"{b['ratio_at_matmul_rate']:.2f}; with no update at all, "
            f"{b['ratio_without_update']:.2f}")
