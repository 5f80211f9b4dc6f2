"""State features: one set of functions for simulated states and for motion-library frames.

A `KinState` is what both sources provide: root pose and velocities (world frame), hinge
angles and rates, and key-body positions. Policy observations and AMP features are computed
from it by the same code, so demo and policy samples can only differ by the motion itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from motionprior.characters.humanoid28 import BODY_NAMES, KEY_BODIES
from motionprior.env import rotations as R

KEY_BODY_IDS = tuple(BODY_NAMES.index(b) for b in KEY_BODIES)


@dataclass
class KinState:
    root_pos: torch.Tensor  # (N, 3)
    root_quat: torch.Tensor  # (N, 4) w-x-y-z
    root_lin_vel: torch.Tensor  # (N, 3) world
    root_ang_vel: torch.Tensor  # (N, 3) world
    joint_pos: torch.Tensor  # (N, 28)
    joint_vel: torch.Tensor  # (N, 28)
    key_pos: torch.Tensor  # (N, K, 3) world

    @staticmethod
    def from_motion_state(s: dict[str, np.ndarray], device: torch.device | str = "cpu",
                          dtype: torch.dtype = torch.float32) -> KinState:
        """From `MotionLibrary.state` / `interpolate` output (which carries body_pos)."""
        def t(x: np.ndarray) -> torch.Tensor:
            return torch.as_tensor(x, dtype=dtype, device=device)

        return KinState(t(s["root_pos"]), t(s["root_quat"]), t(s["root_lin_vel"]),
                        t(s["root_ang_vel"]), t(s["joint_pos"]), t(s["joint_vel"]),
                        t(s["body_pos"][:, list(KEY_BODY_IDS)]))


def _heading_inv(state: KinState) -> torch.Tensor:
    return R.yaw_quat(-R.heading(state.root_quat))


def global_features(state: KinState) -> torch.Tensor:
    """Root height, root orientation without heading (tan-norm), root linear and angular
    velocity in the heading frame, key-body positions relative to the root in the heading
    frame: 1 + 6 + 3 + 3 + 3K."""
    hinv = _heading_inv(state)
    n = state.root_pos.shape[0]
    local_rot = R.quat_mul(hinv, state.root_quat)
    key_rel = state.key_pos - state.root_pos[:, None, :]
    hk = hinv[:, None, :].expand(-1, key_rel.shape[1], -1)
    return torch.cat([
        state.root_pos[:, 2:3],
        R.tan_norm(local_rot),
        R.quat_rotate(hinv, state.root_lin_vel),
        R.quat_rotate(hinv, state.root_ang_vel),
        R.quat_rotate(hk, key_rel).reshape(n, -1),
    ], dim=-1)


def local_features(state: KinState) -> torch.Tensor:
    """Joint-level features: hinge angles and rates, key bodies relative to the root in the
    root's own frame: 28 + 28 + 3K."""
    n = state.root_pos.shape[0]
    qinv = R.quat_conjugate(state.root_quat)
    key_rel = state.key_pos - state.root_pos[:, None, :]
    qk = qinv[:, None, :].expand(-1, key_rel.shape[1], -1)
    return torch.cat([state.joint_pos, state.joint_vel,
                      R.quat_rotate(qk, key_rel).reshape(n, -1)], dim=-1)


def amp_features(state: KinState) -> torch.Tensor:
    """The AMP paper's Φ(s): root height, orientation, velocities (heading frame), joint
    angles and rates, key-body positions (heading frame): 1+6+3+3+28+28+3K. Also the policy
    observation."""
    g = global_features(state)
    k = 3 * state.key_pos.shape[1]
    return torch.cat([g[:, :13], state.joint_pos, state.joint_vel, g[:, 13:13 + k]], dim=-1)
