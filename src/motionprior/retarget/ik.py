"""Inverse kinematics of humanoid28 onto key-point trajectories, with mink.

Each frame solves for the pose whose key points (`keypoints.KEY_POINTS`) are nearest the
targets, in the weighted least-squares sense, within the hinges' limits: mink's differential
IK (a QP per iteration, daqp), warm-started from the previous frame, plus a small posture
task that settles the directions the targets leave free (e.g. the twist of a straight arm).
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from motionprior.characters import humanoid28
from motionprior.retarget.keypoints import CHAIN, KEY_POINTS, ORIENTATION_COST
from motionprior.sim.kinematics import split_qpos


@dataclass(frozen=True)
class IKConfig:
    """Settings of the per-frame IK solve."""

    iterations: int = 20
    """IK iterations per frame (warm-started from the previous frame)."""
    first_iterations: int = 300
    """IK iterations on the first frame (from the default pose)."""
    posture_cost: float = 1e-3
    """Weight of the pull toward the default pose, relative to the key points' weights."""
    damping: float = 1e-3
    """Levenberg-Marquardt damping of each QP."""
    tolerance: float = 1e-6
    """Stop a frame's iterations when no key point moved more than this (m)."""


def ik_model() -> mujoco.MjModel:
    """humanoid28 with one site per key point."""
    spec = mujoco.MjSpec.from_string(humanoid28.mjcf())
    for k in KEY_POINTS:
        site = spec.body(k.body).add_site()
        site.name, site.pos = f"kp_{k.name}", list(k.offset)
    return spec.compile()


def rest_keypoints() -> np.ndarray:
    """(K, 3) humanoid28's key points in its default pose (all body frames aligned with the
    world's), root at the origin."""
    model = ik_model()
    data = mujoco.MjData(model)
    data.qpos[:] = model.qpos0
    data.qpos[:3] = 0.0
    mujoco.mj_kinematics(model, data)
    return np.array([data.site(f"kp_{k.name}").xpos for k in KEY_POINTS])


def proportional_targets(keys: np.ndarray, orientations: dict[str, np.ndarray]
                         ) -> np.ndarray:
    """Source key points (T, K, 3) -> targets on humanoid28's proportions (`CHAIN`): from the
    source pelvis outward, each point at its parent's target plus humanoid28's own offset,
    turned by the oriented body it is rigid in, or along the source bone at humanoid28's bone
    length. Matching these instead of the raw points keeps the source's bone directions where
    the two skeletons' proportions differ (arms, spine)."""
    rest = rest_keypoints()
    index = {k.name: i for i, k in enumerate(KEY_POINTS)}
    out = keys.copy()
    for name, (parent, how) in CHAIN.items():  # parents come first
        k, p = index[name], index[parent]
        if how == "bone":
            d = keys[:, k] - keys[:, p]
            d /= np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-9)
            out[:, k] = out[:, p] + d * np.linalg.norm(rest[k] - rest[p])
        else:
            out[:, k] = out[:, p] + orientations[how] @ (rest[k] - rest[p])
    return out


def _initial_qpos(model: mujoco.MjModel, targets: np.ndarray) -> np.ndarray:
    """Default pose at the target pelvis, facing the way the target hips say (the pelvis's
    y axis points from the right hip to the left)."""
    names = [k.name for k in KEY_POINTS]
    left = targets[names.index("left_hip")] - targets[names.index("right_hip")]
    yaw = np.arctan2(left[1], left[0]) - np.pi / 2
    q = model.qpos0.copy()
    q[:3] = targets[names.index("pelvis")]
    q[3:7] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
    return q


def solve(targets: np.ndarray, orientations: dict[str, np.ndarray] | None = None,
          cfg: IKConfig | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(T, K, 3) key-point targets (metres, z up) and optional (T, 3, 3) world orientation
    targets of bodies (`ORIENTATION_COST` names) -> (T, nq) qpos and (T, K) residual
    distances of the solved key points to their targets."""
    cfg = cfg or IKConfig()
    model = ik_model()
    conf = mink.Configuration(model)
    tasks = [mink.FrameTask(f"kp_{k.name}", "site", position_cost=k.weight,
                            orientation_cost=0.0) for k in KEY_POINTS]
    orientations = orientations or {}
    turn = [mink.FrameTask(b, "body", position_cost=0.0, orientation_cost=ORIENTATION_COST[b])
            for b in orientations]
    posture = mink.PostureTask(model, cost=cfg.posture_cost)
    posture.set_target(model.qpos0)
    limits = [mink.ConfigurationLimit(model)]
    site_ids = [model.site(f"kp_{k.name}").id for k in KEY_POINTS]
    qpos = np.zeros((len(targets), model.nq))
    residual = np.zeros(targets.shape[:2])

    def solve_frame(t: int, iterations: int) -> None:
        for task, p in zip(tasks, targets[t], strict=True):
            task.set_target(mink.SE3.from_translation(p))
        for task in turn:
            rot = mink.SO3.from_matrix(orientations[task.frame_name][t])
            task.set_target(mink.SE3.from_rotation(rot))
        last = conf.data.site_xpos[site_ids].copy()
        for _ in range(iterations):
            vel = mink.solve_ik(conf, [*tasks, *turn, posture], 1.0, "daqp",
                                damping=cfg.damping, limits=limits)
            conf.integrate_inplace(vel, 1.0)
            now = conf.data.site_xpos[site_ids]
            if np.abs(now - last).max() < cfg.tolerance:
                break
            last = now.copy()
        qpos[t] = conf.q
        residual[t] = np.linalg.norm(conf.data.site_xpos[site_ids] - targets[t], axis=-1)

    conf.update(_initial_qpos(model, targets[0]))
    solve_frame(0, cfg.first_iterations)
    for t in range(1, len(targets)):
        solve_frame(t, cfg.iterations)
    if len(targets) > 1:
        # the first frame, solved from the default pose, may have settled in another branch
        # of the redundant joints (a shoulder's twist) than the warm-started rest: solve it
        # again from the second frame's pose
        conf.update(qpos[1])
        solve_frame(0, cfg.first_iterations)
    return qpos, residual


def qpos_parts(qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(T, nq) -> root position, root quaternion (renormalised), hinge angles."""
    root_pos, quat, joints = split_qpos(qpos)
    quat = quat / np.linalg.norm(quat, axis=-1, keepdims=True)
    return root_pos, quat, joints
