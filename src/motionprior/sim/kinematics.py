"""Forward kinematics of motions through MuJoCo, batched over frames."""

from __future__ import annotations

import functools
from dataclasses import replace

import mujoco
import mujoco.batch
import numpy as np

from motionprior.characters import humanoid28
from motionprior.motion import quat as Q
from motionprior.motion.motion import Motion

# MuJoCo's layout of a free joint followed by hinges: qpos (pos 3, quat 4, hinges), qvel
# (world linear velocity 3, body-frame angular velocity 3, hinge rates)
ROOT_POS, ROOT_QUAT, QPOS_JOINTS = slice(0, 3), slice(3, 7), slice(7, None)
ROOT_LIN_VEL, ROOT_LOCAL_ANG_VEL, QVEL_JOINTS = slice(0, 3), slice(3, 6), slice(6, None)


def split_qpos(qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(root_pos, root_quat, joint_pos) of (N, nq) qpos."""
    return qpos[:, ROOT_POS], qpos[:, ROOT_QUAT], qpos[:, QPOS_JOINTS]


def split_qvel(qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(root linear velocity (world), root angular velocity (body frame), joint rates)."""
    return qvel[:, ROOT_LIN_VEL], qvel[:, ROOT_LOCAL_ANG_VEL], qvel[:, QVEL_JOINTS]


def motion_qpos(root_pos: np.ndarray, root_quat: np.ndarray, joint_pos: np.ndarray) -> np.ndarray:
    """(..., 35) MuJoCo qpos: free joint (pos, quat w-x-y-z), then the 28 hinges."""
    return np.concatenate([root_pos, root_quat, joint_pos], axis=-1)


def motion_qvel(root_quat: np.ndarray, root_lin_vel: np.ndarray, root_ang_vel: np.ndarray,
                joint_vel: np.ndarray) -> np.ndarray:
    """(..., 34) MuJoCo qvel; a free joint's angular velocity is in the body frame."""
    local_w = Q.quat_rotate(Q.quat_conjugate(root_quat), root_ang_vel)
    return np.concatenate([root_lin_vel, local_w, joint_vel], axis=-1)


def forward_kinematics(model: mujoco.MjModel, qpos: np.ndarray,
                       nthread: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Body positions (N, 15, 3) and rotations (N, 15, 4) for N configurations."""
    qpos = np.asarray(qpos, dtype=np.float64).reshape(-1, model.nq)
    batch = mujoco.batch.Batch(model, nsim=qpos.shape[0], nthread=nthread)
    xpos, xquat = batch.bind("xpos"), batch.bind("xquat")
    batch.qpos = qpos
    batch.forward(stage=mujoco.mjtStage.mjSTAGE_POS)
    return xpos[:, 1:].copy(), xquat[:, 1:].copy()  # drop the world body


def with_kinematics(motion: Motion, model: mujoco.MjModel | None = None) -> Motion:
    """The motion with body_pos/body_quat filled in by MuJoCo forward kinematics."""
    model = model or humanoid28.build_model()
    pos, quat = forward_kinematics(model, motion_qpos(motion.root_pos, motion.root_quat,
                                                      motion.joint_pos))
    return replace(motion, body_pos=pos, body_quat=quat)


@functools.lru_cache(maxsize=4)
def _scratch_data(model: mujoco.MjModel) -> mujoco.MjData:
    # an MjData costs ~1 ms to make, more than the FK of the few states of a typical reset
    return mujoco.MjData(model)


@functools.cache
def fk_model() -> mujoco.MjModel:
    """humanoid28 for kinematics only (its timestep is irrelevant to FK)."""
    return humanoid28.build_model()


def pose_bodies(pose: dict[str, np.ndarray], model: mujoco.MjModel | None = None) -> np.ndarray:
    """(N, 15, 3) body positions of interpolated poses (root_pos, root_quat, joint_pos): FK of
    the blended pose, the single path for reference body positions."""
    qpos = motion_qpos(pose["root_pos"], pose["root_quat"], pose["joint_pos"])
    return body_positions(model or fk_model(), qpos)


def body_positions(model: mujoco.MjModel, qpos: np.ndarray) -> np.ndarray:
    """(N, 15, 3) body positions of N configurations, for the few thousand interpolated poses
    of a discriminator batch: mj_kinematics on one MjData skips the collision and inertia work
    of a Batch's position stage (about 3x faster at that size)."""
    qpos = np.asarray(qpos, dtype=np.float64).reshape(-1, model.nq)
    data = _scratch_data(model)
    out = np.empty((qpos.shape[0], model.nbody - 1, 3))
    for i, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        out[i] = data.xpos[1:]
    return out
