"""Tasks: each supplies its own observation and a task reward r_G in [0, 1].

Reward terms are small pure functions; task objects only hold per-world targets.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import torch

from motionprior.env import rotations as R


def heading_reward(target_dir: torch.Tensor, target_speed: torch.Tensor,
                   root_lin_vel: torch.Tensor) -> torch.Tensor:
    """AMP paper's target-heading reward exp(-0.25 (v* - d*.v)^2), no penalty above v*."""
    speed_along = (target_dir * root_lin_vel[:, :2]).sum(-1)
    shortfall = torch.clamp(target_speed - speed_along, min=0.0)
    return torch.exp(-0.25 * shortfall**2)


def heading_errors(target_dir: torch.Tensor, target_speed: torch.Tensor,
                   root_lin_vel: torch.Tensor) -> torch.Tensor:
    """(N, 2): speed error |v* - d*.v| (m/s) and direction error (rad) between the ground
    velocity and the target direction, for evaluation."""
    v = root_lin_vel[:, :2]
    speed_error = (target_speed - (target_dir * v).sum(-1)).abs()
    cross = target_dir[:, 0] * v[:, 1] - target_dir[:, 1] * v[:, 0]
    angle = torch.atan2(cross, (target_dir * v).sum(-1)).abs()
    return torch.stack([speed_error, angle], -1)


@dataclass(frozen=True)
class TaskConfig:
    name: Literal["none", "heading"] = "none"
    """Task: 'none' (pure imitation, r_G = 0) or 'heading' (move in a target direction)."""
    speed_min: float = 0.8
    """Heading task: lowest target speed (m/s)."""
    speed_max: float = 1.3
    """Heading task: highest target speed (m/s)."""
    resample_prob: float = 1.0 / 150.0
    """Heading task: per-step probability of drawing a new target (mean 5 s at 30 Hz)."""
    max_turn: float = 3.14159
    """Heading task: largest change of target direction at a resample (radians)."""


def walking_command(cfg: TaskConfig, speed: float) -> TaskConfig:
    """The heading task as a constant command: walk on along the initial facing at `speed`
    (never resampled), so that an evaluation measures walking, not turning."""
    return TaskConfig(name=cfg.name, speed_min=speed, speed_max=speed, resample_prob=0.0,
                      max_turn=0.0)


class NoTask:
    obs_dim = 0
    has_reward = False

    def __init__(self, num_envs: int, device: torch.device):
        self.num_envs, self.device = num_envs, device

    def reset(self, ids: torch.Tensor, root_quat: torch.Tensor,
              generator: torch.Generator) -> None:
        return None

    def step(self, generator: torch.Generator) -> None:
        return None

    def observation(self, root_quat: torch.Tensor, ids=None) -> torch.Tensor:
        return torch.zeros(len(root_quat), 0, device=self.device)

    def reward(self, root_lin_vel: torch.Tensor) -> torch.Tensor:
        return torch.zeros(self.num_envs, device=self.device)


class HeadingTask:
    """Move along a target ground direction at a target speed; targets change now and then."""

    obs_dim = 3
    has_reward = True

    def __init__(self, cfg: TaskConfig, num_envs: int, device: torch.device):
        self.cfg, self.num_envs, self.device = cfg, num_envs, device
        self.angle = torch.zeros(num_envs, device=device)
        self.speed = torch.full((num_envs,), cfg.speed_min, device=device)

    def _draw(self, ids: torch.Tensor, base: torch.Tensor, generator: torch.Generator) -> None:
        n = len(ids)
        u = torch.rand(2, n, generator=generator, device=self.device)
        self.angle[ids] = base + (2 * u[0] - 1) * self.cfg.max_turn
        self.speed[ids] = self.cfg.speed_min + u[1] * (self.cfg.speed_max - self.cfg.speed_min)

    def reset(self, ids: torch.Tensor, root_quat: torch.Tensor,
              generator: torch.Generator) -> None:
        """New targets for worlds `ids`, whose root orientations are `root_quat` (one row per
        id)."""
        if len(ids):
            self._draw(ids, R.heading(root_quat), generator)

    def step(self, generator: torch.Generator) -> None:
        flip = torch.rand(self.num_envs, generator=generator, device=self.device)
        ids = torch.nonzero(flip < self.cfg.resample_prob).flatten()
        if len(ids):
            self._draw(ids, self.angle[ids], generator)

    @property
    def direction(self) -> torch.Tensor:
        return torch.stack([torch.cos(self.angle), torch.sin(self.angle)], dim=-1)

    def observation(self, root_quat: torch.Tensor, ids=None) -> torch.Tensor:
        """Target direction in the character's heading frame, and the target speed (`ids`:
        of those worlds, whose root orientations `root_quat` are)."""
        sel = slice(None) if ids is None else torch.as_tensor(ids, device=self.device)
        rel = self.angle[sel] - R.heading(root_quat)
        return torch.stack([torch.cos(rel), torch.sin(rel), self.speed[sel]], dim=-1)

    def reward(self, root_lin_vel: torch.Tensor) -> torch.Tensor:
        return heading_reward(self.direction, self.speed, root_lin_vel)

    def errors(self, root_lin_vel: torch.Tensor) -> torch.Tensor:
        return heading_errors(self.direction, self.speed, root_lin_vel)


def task_has_reward(cfg: TaskConfig) -> bool:
    """Whether the configured task gives a reward (read from its class, none built)."""
    return HeadingTask.has_reward if cfg.name == "heading" else NoTask.has_reward


def make_task(cfg: TaskConfig, num_envs: int, device: torch.device) -> NoTask | HeadingTask:
    if cfg.name == "heading":
        return HeadingTask(cfg, num_envs, device)
    return NoTask(num_envs, device)
