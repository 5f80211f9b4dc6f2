"""A source skeleton's motion onto humanoid28: detect units and the up axis, scale by leg
length, put the key points on humanoid28's proportions, solve IK, and report the match.
Front ends (BVH, AMASS) turn their files into a `SourceMotion`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from motionprior.characters import humanoid28
from motionprior.motion.errors import MotionFileError
from motionprior.motion.motion import Motion
from motionprior.retarget import ik
from motionprior.retarget.keypoints import KEY_NAMES, LEG, SOURCE_MAPS, SourceMap, detect_map


@dataclass(frozen=True)
class SourceMotion:
    """A captured skeleton's motion in its own units and axes."""

    names: tuple[str, ...]
    positions: np.ndarray  # (T, J, 3) world joint positions
    rotations: np.ndarray  # (T, J, 3, 3) world joint frames (the identity in the rest pose)
    rest: np.ndarray  # (J, 3) joint positions in the rest pose (every rotation the identity)
    fps: float


# metres per file unit, tried in this order; the one that gives a leg (hip to ankle) nearest
# an adult's 0.8 m wins, if it gives 0.55-1.15 m
UNITS: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001, "inch": 0.0254,
                           "cmu": 0.0254 / 0.45}
ADULT_LEG_M, LEG_RANGE_M = 0.8, (0.55, 1.15)
# thigh + shin: the knee's and the ankle's offsets from their parents
TARGET_LEG_M = float(sum(np.linalg.norm(b.pos) for b in humanoid28.BODIES
                         if b.name in ("right_shin", "right_foot")))


@dataclass(frozen=True)
class RetargetReport:
    """What a retarget did, for `motion info` and dataset reports."""

    source_skeleton: str
    unit: str  # detected or "given"
    metres_per_unit: float
    up_axis: str
    source_leg_m: float
    leg_scale: float  # humanoid28 leg / source leg
    residual_mean_m: float  # key points after IK to their targets, over frames and points
    residual_max_m: float
    residual_per_point_m: dict[str, float]
    proportion_mean_m: float  # scaled source key points to the targets on our proportions
    proportion_max_m: float
    max_joint_step_rad: float  # largest hinge change between two frames (smoothness)
    max_joint_step_joint: str
    p99_joint_step_rad: float
    dropped_first_frame: bool  # a calibration pose before the capture (`drop_rest_frame`)


_KEY = {n: j for j, n in enumerate(KEY_NAMES)}


def leg_length(keys: np.ndarray) -> float:
    """Mean hip-to-ankle length (thigh + shin) of (K, 3) key points of one frame."""
    return float(2 * np.mean([np.linalg.norm(keys[_KEY[a]] - keys[_KEY[b]]) for a, b in LEG]))


def head_rise(keys: np.ndarray) -> np.ndarray:
    """(3,) from the ankles' midpoint to the head, of (K, 3) key points of one frame."""
    return keys[_KEY["head"]] - 0.5 * (keys[_KEY["right_ankle"]] + keys[_KEY["left_ankle"]])


def detect_unit(leg_units: float, path: str | Path) -> tuple[str, float]:
    best = min(UNITS.items(), key=lambda u: abs(np.log(leg_units * u[1] / ADULT_LEG_M)))
    leg = leg_units * best[1]
    if not LEG_RANGE_M[0] <= leg <= LEG_RANGE_M[1]:
        raise MotionFileError(path, f"cannot tell the length unit: the leg measures "
                              f"{leg_units:.4g} units, no unit ({', '.join(UNITS)}) makes that "
                              f"an adult's leg; pass --scale METRES_PER_UNIT")
    return best


def detect_up(keys: np.ndarray, path: str | Path) -> int:
    """The axis (0, 1, 2) along which the head stands above the ankles in frame 0."""
    rise = head_rise(keys)
    axis = int(np.argmax(np.abs(rise)))
    if rise[axis] <= 0 or np.abs(rise[axis]) < 2 * np.sort(np.abs(rise))[-2]:
        raise MotionFileError(path, f"cannot tell the up axis: head minus ankles in the first "
                              f"frame is {np.round(rise, 3).tolist()}")
    return axis


def z_up_rotation(up: int) -> np.ndarray:
    """The proper rotation (no mirror) taking axis `up` (0, 1, 2) to z."""
    return {0: np.array([[0.0, 1, 0], [0, 0, 1], [1, 0, 0]]),  # (x, y, z) -> (y, z, x)
            1: np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]),  # Rx(+90): (x, -z, y)
            2: np.eye(3)}[up]


def rest_axes(src: SourceMotion, smap: SourceMap) -> np.ndarray:
    """(3, 3) columns forward, left, up of the skeleton's rest pose (all joint rotations the
    identity), in the source's coordinates: every joint's frame there is the source's, so
    these are also the directions of humanoid28's body axes (x forward, y left, z up) in each
    source joint."""
    keys = smap.key_positions(src.names, src.rest[None])[0]
    up = head_rise(keys)
    left = keys[_KEY["left_hip"]] - keys[_KEY["right_hip"]]
    up /= np.linalg.norm(up)
    left -= up * (left @ up)
    left /= np.linalg.norm(left)
    return np.stack([np.cross(left, up), left, up], -1)


def source_map(names: tuple[str, ...], path: str | Path) -> SourceMap:
    found = detect_map(names)
    if found is None:
        known = "; ".join(f"{m.name}: {', '.join(sorted(m.joints())[:4])}, ..."
                          for m in SOURCE_MAPS)
        raise MotionFileError(path, f"unknown skeleton ({len(names)} joints: "
                              f"{', '.join(names[:5])}, ...); known skeletons: {known}")
    return found


def source_targets(src: SourceMotion, path: str | Path, scale: float | None = None
                   ) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, object]]:
    """(T, K, 3) key points in metres, z up, scaled to humanoid28's leg; (T, 3, 3) world
    orientations of the bodies that copy a source joint's; and how (units, axes, scale)."""
    smap = source_map(src.names, path)
    keys = smap.key_positions(src.names, src.positions)
    leg_units = leg_length(keys[0])
    if scale is None:
        unit, per_unit = detect_unit(leg_units, path)
    else:
        if not (np.isfinite(scale) and scale > 0):
            raise MotionFileError(path, f"--scale must be a positive number, got {scale}")
        unit, per_unit = "given", float(scale)
    up_axis = detect_up(keys[0], path)
    up = z_up_rotation(up_axis)
    source_leg = leg_units * per_unit
    info = {"source_skeleton": smap.name, "unit": unit, "metres_per_unit": per_unit,
            "up_axis": "xyz"[up_axis], "source_leg_m": source_leg,
            "leg_scale": TARGET_LEG_M / source_leg}
    axes = rest_axes(src, smap)
    index = {n: j for j, n in enumerate(src.names)}
    orientations = {body: up @ src.rotations[:, index[joint]] @ axes
                    for body, joint in smap.frames.items()}
    return keys * per_unit @ up.T * info["leg_scale"], orientations, info


def retarget(src: SourceMotion, path: str | Path, scale: float | None = None,
             ik_cfg: ik.IKConfig | None = None, dropped_first_frame: bool = False
             ) -> tuple[Motion, RetargetReport]:
    """A source skeleton's motion onto humanoid28 (a non-looping clip at its frame rate)."""
    path = Path(path)
    if src.positions.shape[0] < 2:
        raise MotionFileError(path, "a clip needs at least 2 frames")
    keys, orientations, info = source_targets(src, path, scale)
    targets = ik.proportional_targets(keys, orientations)
    qpos, residual = ik.solve(targets, orientations, ik_cfg or ik.IKConfig())
    root_pos, root_quat, joint_pos = ik.qpos_parts(qpos)
    motion = Motion(path.stem, str(path), src.fps, False, root_pos, root_quat, joint_pos)
    proportion = np.linalg.norm(targets - keys, axis=-1)
    step = np.abs(np.diff(joint_pos, axis=0))
    worst = int(np.unravel_index(np.argmax(step), step.shape)[1])
    report = RetargetReport(
        residual_mean_m=float(residual.mean()), residual_max_m=float(residual.max()),
        residual_per_point_m={k: float(r) for k, r in zip(KEY_NAMES, residual.mean(0),
                                                           strict=True)},
        proportion_mean_m=float(proportion.mean()), proportion_max_m=float(proportion.max()),
        max_joint_step_rad=float(step.max()),
        max_joint_step_joint=humanoid28.HINGES[worst].name,
        p99_joint_step_rad=float(np.percentile(step, 99)),
        dropped_first_frame=dropped_first_frame, **info)
    return motion, report
