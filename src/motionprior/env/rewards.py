"""Reward terms as small pure functions of simulated and reference `KinState`s."""

from __future__ import annotations

import torch

from motionprior.env import rotations as R
from motionprior.env.features import KinState, key_bodies_in_heading_frame


def rotation_angle(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Angle (rad) of the rotation taking orientation `b` to `a`, both (N, 4) w-x-y-z."""
    d = R.quat_mul(R.quat_conjugate(b), a)
    return 2.0 * torch.atan2(d[:, 1:].norm(dim=-1), d[:, 0].abs())


def centre_of_mass(bodies: torch.Tensor, masses: torch.Tensor) -> torch.Tensor:
    """(N, B, 3) body positions and (B,) masses -> (N, 3) mass-weighted centre. Applied to
    the body frames' origins of both the character and the reference, so the two centres are
    the same function of the pose."""
    return (bodies * masses[:, None]).sum(-2) / masses.sum()


def tracking_reward(sim: KinState, ref: KinState, sim_com: torch.Tensor, ref_com: torch.Tensor,
                    w_pose: float = 0.65, w_vel: float = 0.1, w_end: float = 0.15,
                    w_com: float = 0.1) -> torch.Tensor:
    """DeepMimic's imitation reward (Peng et al. 2018, eq. 4-8, its weights and scales), in
    [0, 1], against the (re-anchored) time-synchronised reference:

        pose  exp(-2 (sum_j (q_j - q^_j)^2 + angle(root, root^)^2))   hinge angles, root turn
        vel   exp(-0.1 sum_j (dq_j - dq^_j)^2)                        hinge rates
        end   exp(-40 sum_e |p_e - p^_e|^2)      hands and feet relative to the root, each in
                                                 its own heading frame
        com   exp(-10 |c - c^|^2)                centres of mass (world)
    """
    pose = ((sim.joint_pos - ref.joint_pos) ** 2).sum(-1) + rotation_angle(
        sim.root_quat, ref.root_quat) ** 2
    vel = ((sim.joint_vel - ref.joint_vel) ** 2).sum(-1)
    end = ((key_bodies_in_heading_frame(sim) - key_bodies_in_heading_frame(ref)) ** 2).sum(
        (-1, -2))
    com = ((sim_com - ref_com) ** 2).sum(-1)
    return (w_pose * torch.exp(-2.0 * pose) + w_vel * torch.exp(-0.1 * vel)
            + w_end * torch.exp(-40.0 * end) + w_com * torch.exp(-10.0 * com))
