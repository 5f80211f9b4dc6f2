"""Reward terms as small pure functions of simulated and reference `KinState`s."""

from __future__ import annotations

import torch

from motionprior.env.features import KinState


def tracking_reward(sim: KinState, ref: KinState, w_pose: float = 0.65, w_vel: float = 0.1,
                    w_end: float = 0.15, w_root: float = 0.1) -> torch.Tensor:
    """DeepMimic-style imitation reward against the time-synchronised reference, in [0, 1]:
    joint angles, joint rates, root-relative end effectors, root position."""
    pose = ((sim.joint_pos - ref.joint_pos) ** 2).sum(-1)
    vel = ((sim.joint_vel - ref.joint_vel) ** 2).sum(-1)
    ee_sim = sim.key_pos - sim.root_pos[:, None]
    ee_ref = ref.key_pos - ref.root_pos[:, None]
    end = ((ee_sim - ee_ref) ** 2).sum((-1, -2))
    root = ((sim.root_pos - ref.root_pos) ** 2).sum(-1)
    return (w_pose * torch.exp(-2.0 * pose) + w_vel * torch.exp(-0.1 * vel)
            + w_end * torch.exp(-40.0 * end) + w_root * torch.exp(-10.0 * root))
