"""Defects of motion clips, found by `inspect` and repaired by opt-in pure fixes.

Shipped clips have defects that silently corrupt training: the IsaacGymEnvs walk stores every
pose twice (30 fps labelled 60 fps, so finite-difference velocities alternate 0 and double),
starts 8 cm below the floor, and does not loop. `inspect` reports such things; `dedup`,
`ground`, `trim_loop` and `clamp_limits` each return a new Motion with the fix's name appended
to `fixes`. Nothing is changed unless asked.

Pure numpy: ground contact and loop matching read `body_pos`/`body_quat`, which the caller
attaches beforehand (`motionprior.sim.kinematics.with_kinematics`). Fixes that move the whole
body rigidly or drop frames keep those arrays consistent; `clamp_limits` drops them.
"""

from __future__ import annotations

from dataclasses import replace
from itertools import product

import numpy as np

from motionprior.characters.humanoid28 import BODIES, BODY_NAMES, FOOT_BODIES, HINGES
from motionprior.characters.humanoid28 import joint_ranges as _joint_ranges
from motionprior.motion import quat as Q
from motionprior.motion.motion import Motion
from motionprior.motion.pose_error import pose_cost_matrix

DUPLICATE_TOL = 1e-6  # consecutive poses closer than this (any coordinate) are one pose
LIMIT_TOL = 1e-6  # rad; excess below this is rounding, not a violation
BELOW_FLOOR_M = 0.01  # a frame whose lowest foot point is deeper than this penetrates
# A loop found by trim_loop must span at least this share of the clip and this many seconds,
# so a pose is not "matched" by its own neighbours.
MIN_LOOP_FRACTION = 1.0 / 3.0
MIN_LOOP_SECONDS = 0.3


def _needs_kinematics(motion: Motion, what: str) -> tuple[np.ndarray, np.ndarray]:
    if motion.body_pos is None or motion.body_quat is None:
        raise ValueError(f"{what} needs body positions: attach them with "
                         "motionprior.sim.kinematics.with_kinematics first")
    return motion.body_pos, motion.body_quat


# --------------------------------------------------------------------------- measurements


def duplicate_mask(motion: Motion) -> np.ndarray:
    """(T,) True where frame i repeats frame i-1 (root pose and hinges within DUPLICATE_TOL)."""
    dq = np.minimum(np.abs(np.diff(motion.root_quat, axis=0)),
                    np.abs(motion.root_quat[1:] + motion.root_quat[:-1]))  # q and -q agree
    diff = np.concatenate([np.abs(np.diff(motion.root_pos, axis=0)), dq,
                           np.abs(np.diff(motion.joint_pos, axis=0))], axis=1)
    return np.concatenate([[False], diff.max(axis=1) <= DUPLICATE_TOL])


def foot_corners() -> np.ndarray:
    """(2, 8, 3) corners of the foot boxes in their bodies' frames, FOOT_BODIES order."""
    out = []
    for name in FOOT_BODIES:
        b = next(x for x in BODIES if x.name == name)
        half = np.array(b.size)
        signs = np.array(list(product((-1.0, 1.0), repeat=3)))
        out.append(np.array(b.geom_pos) + signs * half)
    return np.stack(out)


def lowest_foot_point(motion: Motion) -> np.ndarray:
    """(T,) world height of the lowest foot-box corner in each frame."""
    pos, quat = _needs_kinematics(motion, "ground contact")
    idx = [BODY_NAMES.index(n) for n in FOOT_BODIES]
    corners = foot_corners()[None]  # (1, 2, 8, 3)
    world = pos[:, idx, None, :] + Q.quat_rotate(quat[:, idx, None, :], corners)
    return world[..., 2].reshape(len(pos), -1).min(axis=1)


def loop_match(motion: Motion) -> tuple[float, int, float]:
    """(last->first pose distance, best start frame, its distance to the last frame).

    Distances are the project's AMP pose error (root-relative, metres). The best start is the
    frame j whose pose best matches the last frame among those leaving a loop of at least
    MIN_LOOP_FRACTION of the clip and MIN_LOOP_SECONDS; cutting the clip to [j, T-1] then gives
    a clip whose last frame matches its first.
    """
    pos, _ = _needs_kinematics(motion, "loop matching")
    cost = pose_cost_matrix(pos[-1:], pos)[0]
    t = motion.num_frames
    min_len = max(2, int(np.ceil(MIN_LOOP_FRACTION * (t - 1))),
                  int(np.ceil(MIN_LOOP_SECONDS * motion.fps)))
    last_start = t - 1 - min_len
    if last_start < 0:
        return float(cost[0]), 0, float(cost[0])
    j = int(np.argmin(cost[:last_start + 1]))
    return float(cost[0]), j, float(cost[j])


def limit_violations(motion: Motion) -> dict[str, dict[str, float]]:
    """Hinges outside humanoid28.joint_ranges(): max excess (rad) and number of frames."""
    rng = _joint_ranges()
    q = motion.joint_pos
    excess = np.maximum(rng[:, 0] - q, q - rng[:, 1])
    out: dict[str, dict[str, float]] = {}
    for i, h in enumerate(HINGES):
        bad = excess[:, i] > LIMIT_TOL
        if bad.any():
            out[h.name] = {"max_excess_rad": round(float(excess[:, i].max()), 4),
                           "frames": int(bad.sum())}
    return out


def angle_wraps(motion: Motion) -> dict[str, int]:
    """Hinges with frame-to-frame jumps larger than pi (an unwrapping failure), and how many."""
    jumps = np.abs(np.diff(motion.joint_pos, axis=0)) > np.pi
    return {h.name: int(jumps[:, i].sum()) for i, h in enumerate(HINGES) if jumps[:, i].any()}


def inspect(motion: Motion) -> dict[str, object]:
    """Health report; ground and loop sections need body_pos/body_quat (else they are None)."""
    dup = duplicate_mask(motion)
    t = motion.num_frames
    twice = t % 2 == 0 and bool(dup[1::2].all())
    report: dict[str, object] = {
        "duplicates": {
            "count": int(dup.sum()),
            "unique_poses": int(t - dup.sum()),
            "every_pose_twice": twice,
            # the rate the poses really change at
            "effective_fps": round(motion.fps / 2, 4) if twice else None,
        },
        "joint_limits": limit_violations(motion),
        "angle_wraps": angle_wraps(motion),
        "ground": None,
        "loop": None,
    }
    if motion.body_pos is None:
        return report
    low = lowest_foot_point(motion)
    report["ground"] = {
        "min_m": round(float(low.min()), 4), "max_m": round(float(low.max()), 4),
        "first_m": round(float(low[0]), 4), "last_m": round(float(low[-1]), 4),
        "frames_below_1cm": int((low < -BELOW_FLOOR_M).sum()),
    }
    last_first, best, best_d = loop_match(motion)
    loop: dict[str, object] = {"loops": motion.loop, "last_to_first_m": round(last_first, 4)}
    if not motion.loop:
        loop["best_start_frame"] = best
        loop["best_start_m"] = round(best_d, 4)
    report["loop"] = loop
    return report


def findings(report: dict[str, object], fps: float | None = None) -> list[str]:
    """One human-readable line per defect in an `inspect` report (empty: nothing found)."""
    out: list[str] = []
    dup = report["duplicates"]
    if dup["every_pose_twice"]:
        out.append(f"every pose stored twice: {dup['unique_poses']} poses at "
                   f"{dup['effective_fps']:g} fps" + (f" labelled {fps:g} fps" if fps else ""))
    elif dup["count"]:
        out.append(f"{dup['count']} duplicated consecutive frames")
    g = report["ground"]
    if g is not None and (g["min_m"] < -BELOW_FLOOR_M or g["first_m"] > BELOW_FLOOR_M):
        out.append(f"lowest foot point {g['min_m']:+.3f}..{g['max_m']:+.3f} m "
                   f"(first {g['first_m']:+.3f}, last {g['last_m']:+.3f}); "
                   f"{g['frames_below_1cm']} frames >1 cm below the floor")
    lp = report["loop"]
    if lp is not None:
        if lp["loops"] and lp["last_to_first_m"] > 0.02:
            out.append(f"loops but last frame is {lp['last_to_first_m']:.3f} m from the first")
        elif not lp["loops"]:
            out.append(f"does not loop: last->first {lp['last_to_first_m']:.3f} m; last frame "
                       f"matches frame {lp['best_start_frame']} within "
                       f"{lp['best_start_m'] * 100:.1f} cm")
    lim = report["joint_limits"]
    if lim:
        worst = max(lim.items(), key=lambda kv: kv[1]["max_excess_rad"])
        out.append(f"{len(lim)} hinges beyond limits (worst {worst[0]} by "
                   f"{worst[1]['max_excess_rad']:.3f} rad in {worst[1]['frames']} frames)")
    if report["angle_wraps"]:
        out.append(f"angle wraps (>pi jumps) in {sorted(report['angle_wraps'])}")
    return out


# --------------------------------------------------------------------------- fixes


def _take(motion: Motion, idx: np.ndarray, **changes) -> Motion:
    """Frames idx of the motion (FK arrays included) with other fields changed."""
    arrays = {k: getattr(motion, k)[idx] for k in ("root_pos", "root_quat", "joint_pos")}
    for k in ("body_pos", "body_quat"):
        arr = getattr(motion, k)
        arrays[k] = None if arr is None else arr[idx]
    return replace(motion, **arrays, **changes)


def dedup(motion: Motion) -> Motion:
    """Drop frames repeating the previous one; fps = kept intervals / time they span."""
    idx = np.flatnonzero(~duplicate_mask(motion))
    if len(idx) < 2:
        raise ValueError(f"{motion.name}: every frame is the same pose; nothing left to play")
    span = (idx[-1] - idx[0]) / motion.fps
    fps = (len(idx) - 1) / span if span > 0 else motion.fps
    return _take(motion, idx, fps=float(fps), fixes=motion.fixes + ("dedup",))


def ground(motion: Motion, mode: str = "clip") -> Motion:
    """Shift root height so the lowest foot point is 0: once for the clip, or per frame.

    'clip' moves the clip's deepest foot point to the floor (flight phases stay); 'frame' puts
    a foot on the floor in every frame (removes root-height drift, but also any flight phase).
    """
    if mode not in ("clip", "frame"):
        raise ValueError(f"ground mode must be 'clip' or 'frame', got {mode!r}")
    low = lowest_foot_point(motion)
    dz = np.full(motion.num_frames, -low.min()) if mode == "clip" else -low
    root_pos = motion.root_pos.copy()
    root_pos[:, 2] += dz
    body_pos = motion.body_pos.copy()
    body_pos[..., 2] += dz[:, None]
    return replace(motion, root_pos=root_pos, body_pos=body_pos,
                   fixes=motion.fixes + (f"ground-{mode}",))


def trim_loop(motion: Motion) -> Motion:
    """Cut to [best start, last frame] (see `loop_match`) and mark the clip as looping."""
    _, start, _ = loop_match(motion)
    return _take(motion, np.arange(start, motion.num_frames), loop=True,
                 fixes=motion.fixes + ("trim-loop",))


def clamp_limits(motion: Motion) -> Motion:
    """Clip hinge angles into humanoid28.joint_ranges(); forward kinematics are dropped."""
    rng = _joint_ranges()
    joint_pos = np.clip(motion.joint_pos, rng[:, 0], rng[:, 1])
    return motion.with_frames(joint_pos=joint_pos, fixes=motion.fixes + ("clamp-limits",))
