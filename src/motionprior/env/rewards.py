"""Reward terms as small pure functions of simulated and reference `KinState`s.

The tracking reward follows the DeepMimic code (`cSceneImitate::CalcRewardImitate`), not the
paper's equations: the code averages the per-joint pose and velocity errors with the
character's joint weights (normalised to sum 1) where the paper writes a sum, and uses an
end-effector scale of 10 (paper 40), a root term and the centre of mass's velocity. With the
paper's sum over our 28 hinges the pose term is about 13x sharper: a policy 0.2 rad off on
every hinge earns exp(-2.24) = 0.11 of it instead of exp(-0.17) = 0.85, and learning to stay
up took 7.6M samples (results/tracking).
"""

from __future__ import annotations

import torch

from motionprior.characters import humanoid28
from motionprior.env import rotations as R
from motionprior.env.features import KinState, key_bodies_in_heading_frame

# DeepMimic joints in hinge order (each a slice of the 28 hinges) and their normalised
# weights, the root's first.
_JOINT_DOFS: tuple[slice, ...] = tuple(humanoid28.dof_slices().values())
_weights = [humanoid28.DIFF_WEIGHTS["root"]] + [
    humanoid28.DIFF_WEIGHTS[j] for j in humanoid28.dof_slices()]
JOINT_WEIGHTS = torch.tensor(_weights) / sum(humanoid28.DIFF_WEIGHTS.values())
_HINGE_AXES = torch.tensor([h.axis for h in humanoid28.HINGES])


def rotation_angle(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Angle (rad) of the rotation taking orientation `b` to `a`, both (..., 4) w-x-y-z."""
    d = R.quat_mul(R.quat_conjugate(b), a)
    return 2.0 * torch.atan2(d[..., 1:].norm(dim=-1), d[..., 0].abs())


def joint_rotations(joint_pos: torch.Tensor) -> torch.Tensor:
    """(N, 28) hinge angles -> (N, J, 4) rotation of each DeepMimic joint (its hinges
    composed in order, as MuJoCo composes a body's joints)."""
    half = 0.5 * joint_pos[..., None]
    q = torch.cat([torch.cos(half), torch.sin(half) * _HINGE_AXES.to(joint_pos)], dim=-1)
    out = []
    for dofs in _JOINT_DOFS:
        r = q[:, dofs.start]
        for i in range(dofs.start + 1, dofs.stop):
            r = R.quat_mul(r, q[:, i])
        out.append(r)
    return torch.stack(out, dim=1)


def pose_error(sim: KinState, ref: KinState) -> torch.Tensor:
    """Weighted mean over joints (root first) of the squared rotation angle to the reference."""
    angles = torch.cat([rotation_angle(sim.root_quat, ref.root_quat)[:, None],
                        rotation_angle(joint_rotations(sim.joint_pos),
                                       joint_rotations(ref.joint_pos))], dim=-1)
    return (JOINT_WEIGHTS.to(angles) * angles.square()).sum(-1)


def velocity_error(sim: KinState, ref: KinState) -> torch.Tensor:
    """Weighted mean over joints of the squared velocity error: the root's angular velocity,
    each joint's hinge rates (a ball joint's three Euler rates for its angular velocity)."""
    dq = (sim.joint_vel - ref.joint_vel).square()
    per_joint = torch.stack([dq[:, s].sum(-1) for s in _JOINT_DOFS], dim=-1)
    err = torch.cat([(sim.root_ang_vel - ref.root_ang_vel).square().sum(-1)[:, None],
                     per_joint], dim=-1)
    return (JOINT_WEIGHTS.to(err) * err).sum(-1)


def end_effectors_in_heading_frame(state: KinState) -> torch.Tensor:
    """(N, K, 3) hands and feet (DeepMimic's end effectors) in the root's heading frame:
    horizontally relative to the root, vertically their height above the ground."""
    rel = key_bodies_in_heading_frame(state)
    return torch.cat([rel[..., :2], state.key_pos[..., 2:]], dim=-1)


def root_error(sim: KinState, ref: KinState) -> torch.Tensor:
    """|dp|^2 + 0.1 angle^2 + 0.01 |dv|^2 + 0.001 |dw|^2 of the root (world frame)."""
    return ((sim.root_pos - ref.root_pos).square().sum(-1)
            + 0.1 * rotation_angle(sim.root_quat, ref.root_quat).square()
            + 0.01 * (sim.root_lin_vel - ref.root_lin_vel).square().sum(-1)
            + 0.001 * (sim.root_ang_vel - ref.root_ang_vel).square().sum(-1))


def centre_of_mass(bodies: torch.Tensor, masses: torch.Tensor) -> torch.Tensor:
    """(N, B, 3) body positions and (B,) masses -> (N, 3) mass-weighted centre. Applied to
    the body frames' origins of both the character and the reference, so the two centres are
    the same function of the pose."""
    return (bodies * masses[:, None]).sum(-2) / masses.sum()


def tracking_reward(sim: KinState, ref: KinState, sim_com_vel: torch.Tensor,
                    ref_com_vel: torch.Tensor, w_pose: float = 0.5, w_vel: float = 0.05,
                    w_end: float = 0.15, w_root: float = 0.2, w_com: float = 0.1
                    ) -> torch.Tensor:
    """DeepMimic's imitation reward (its code's weights and scales), in [0, 1], against the
    (re-anchored) time-synchronised reference and the two centre-of-mass velocities:

        pose  exp(-2 pose_error)          weighted mean of squared joint rotation angles
        vel   exp(-0.1 velocity_error)    weighted mean of squared joint velocity errors
        end   exp(-10 sum_e |p_e - p^_e|^2)   hands and feet in the heading frame
        root  exp(-5 root_error)
        com   exp(-10 * 0.1 |v_c - v^_c|^2)   centre-of-mass velocity
    """
    end = (end_effectors_in_heading_frame(sim)
           - end_effectors_in_heading_frame(ref)).square().sum((-1, -2))
    com = 0.1 * (sim_com_vel - ref_com_vel).square().sum(-1)
    return (w_pose * torch.exp(-2.0 * pose_error(sim, ref))
            + w_vel * torch.exp(-0.1 * velocity_error(sim, ref))
            + w_end * torch.exp(-10.0 * end) + w_root * torch.exp(-5.0 * root_error(sim, ref))
            + w_com * torch.exp(-10.0 * com))
