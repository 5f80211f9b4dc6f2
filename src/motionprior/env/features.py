"""State features: one set of functions for simulated states and for motion-library frames.

A `KinState` is what both sources provide: root pose and velocities (world frame), hinge
angles and rates, and key-body positions. Policy observations and AMP features are computed
from it by the same code, so demo and policy samples can only differ by the motion itself.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import torch

from motionprior.characters.humanoid28 import BODY_NAMES, KEY_BODIES, NUM_DOF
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


def consecutive_slices(sizes: dict[str, int]) -> dict[str, slice]:
    """Name -> its columns, for parts of these sizes laid side by side in this order."""
    out, start = {}, 0
    for name, size in sizes.items():
        out[name] = slice(start, start + size)
        start += size
    return out


@dataclass(frozen=True)
class StateLayout:
    """The packed state vector: a `KinState`'s fields in order, flattened. Sizes come from the
    character (hinge count, key bodies); every producer and consumer of packed states (the env's
    history windows, demo windows, discriminator inputs) goes through `pack` / `unpack`."""

    num_dof: int = NUM_DOF
    num_key: int = len(KEY_BODY_IDS)

    @property
    def sizes(self) -> dict[str, int]:
        """Field name -> number of floats, in `KinState` order."""
        per_field = {"root_pos": 3, "root_quat": 4, "root_lin_vel": 3, "root_ang_vel": 3,
                     "joint_pos": self.num_dof, "joint_vel": self.num_dof,
                     "key_pos": 3 * self.num_key}
        return {f.name: per_field[f.name] for f in fields(KinState)}

    @property
    def dim(self) -> int:
        return sum(self.sizes.values())

    def slices(self) -> dict[str, slice]:
        return consecutive_slices(self.sizes)

    def pack(self, s: KinState) -> torch.Tensor:
        """(N, dim) from a KinState of N states."""
        n = s.root_pos.shape[0]
        return torch.cat([getattr(s, name).reshape(n, -1) for name in self.sizes], dim=-1)

    def unpack(self, v: torch.Tensor) -> KinState:
        """Inverse of `pack`; (..., dim) inputs are flattened over their leading dims."""
        v = v.reshape(-1, self.dim)
        parts = {name: v[:, sl] for name, sl in self.slices().items()}
        parts["key_pos"] = parts["key_pos"].reshape(v.shape[0], self.num_key, 3)
        return KinState(**parts)


LAYOUT = StateLayout()
"""humanoid28's state layout."""


def _heading_inv(state: KinState) -> torch.Tensor:
    return R.yaw_quat(-R.heading(state.root_quat))


def key_bodies_in_heading_frame(state: KinState) -> torch.Tensor:
    """(N, K, 3) key-body positions relative to the root, in the root's heading frame."""
    hinv = _heading_inv(state)
    key_rel = state.key_pos - state.root_pos[:, None, :]
    return R.quat_rotate(hinv[:, None, :].expand(-1, key_rel.shape[1], -1), key_rel)


def _root_parts(state: KinState) -> tuple[torch.Tensor, ...]:
    """Root height, root orientation without heading (tan-norm), root linear and angular
    velocity in the heading frame, key-body positions relative to the root in the heading
    frame: (1, 6, 3, 3, 3K) per state."""
    hinv = _heading_inv(state)
    n = state.root_pos.shape[0]
    local_rot = R.quat_mul(hinv, state.root_quat)
    return (state.root_pos[:, 2:3], R.tan_norm(local_rot),
            R.quat_rotate(hinv, state.root_lin_vel), R.quat_rotate(hinv, state.root_ang_vel),
            key_bodies_in_heading_frame(state).reshape(n, -1))


def global_features(state: KinState) -> torch.Tensor:
    """The root-level parts of `_root_parts`, concatenated: 1 + 6 + 3 + 3 + 3K."""
    return torch.cat(_root_parts(state), dim=-1)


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
    height, tilt, lin_vel, ang_vel, key = _root_parts(state)
    return torch.cat([height, tilt, lin_vel, ang_vel, state.joint_pos, state.joint_vel, key],
                     dim=-1)


def differential_groups(layout: StateLayout = LAYOUT) -> dict[str, slice]:
    """The parts of `differential_features`, in order: name -> its columns."""
    return consecutive_slices({"root position": 3, "root rotation": 6,
                               "joint angles": layout.num_dof, "key bodies": 3 * layout.num_key,
                               "root velocities": 6, "joint rates": layout.num_dof})


def differential_features(state: KinState) -> torch.Tensor:
    """What ADD compares of a state with its time-synchronised reference (groups:
    `differential_groups`): root position and orientation (tan-norm) in the world, where the
    reference fixes both; hinge angles; key bodies relative to the root in the root's
    heading frame (so a heading error counts once, in the orientation); root linear and
    angular velocity in the world; hinge rates. Its difference is zero exactly when the two
    states agree on all of them."""
    n = state.root_pos.shape[0]
    return torch.cat([state.root_pos, R.tan_norm(state.root_quat), state.joint_pos,
                      key_bodies_in_heading_frame(state).reshape(n, -1), state.root_lin_vel,
                      state.root_ang_vel, state.joint_vel], dim=-1)


def feature_dim(features, layout: StateLayout = LAYOUT) -> int:
    """Width of a feature function's output for states of `layout`."""
    return features(layout.unpack(torch.zeros(1, layout.dim))).shape[-1]
