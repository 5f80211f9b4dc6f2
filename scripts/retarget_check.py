"""External check of the BVH retarget: CMU 07_01 (one of IsaacGymEnvs' six source captures
of its walk) retargeted onto humanoid28, against IsaacGymEnvs' amp_humanoid_walk.npy.

    python scripts/retarget_check.py [--shared ../shared/data] [-o results/retarget]

Both clips on humanoid28 (the poselib file converts exactly: same skeleton), ours resampled
to the reference's 60 fps and turned about the vertical so that the two walk the same way
(their displacement directions, then the best turn within +-10 degrees). The AMP pose error
is root-relative in the world frame, hence the turn. Reports DTW pose error over our whole
clip and over its best-matching segment (the capture starts from standing; the reference is
a walking cycle), per-body errors along the DTW path, speeds and step counts, and writes a
side-by-side side-view picture of six aligned frames.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from motionprior.characters.humanoid28 import BODIES, BODY_NAMES  # noqa: E402
from motionprior.motion.io import load_motion  # noqa: E402
from motionprior.motion.pose_error import dtw_align, dtw_pose_error  # noqa: E402
from motionprior.retarget.bvh_import import bvh_to_motion  # noqa: E402
from motionprior.sim.kinematics import with_kinematics  # noqa: E402


def turn(points: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return points @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]).T


def heading_of(root: np.ndarray) -> float:
    d = root[-1] - root[0]
    return float(np.arctan2(d[1], d[0]))


def steps(bodies: np.ndarray) -> int:
    """Foot crossings along the walking direction (one per step)."""
    fwd = bodies[-1, 0, :2] - bodies[0, 0, :2]
    fwd /= np.linalg.norm(fwd)
    gap = (bodies[:, BODY_NAMES.index("left_foot"), :2]
           - bodies[:, BODY_NAMES.index("right_foot"), :2]) @ fwd
    return int(np.count_nonzero(np.diff(np.sign(gap))))


def speed(bodies: np.ndarray, fps: float) -> float:
    return float(np.linalg.norm(bodies[-1, 0, :2] - bodies[0, 0, :2]) / ((len(bodies) - 1) / fps))


def picture(ours: np.ndarray, ref: np.ndarray, path_i: np.ndarray, path_j: np.ndarray,
            out: Path) -> None:
    parents = [BODY_NAMES.index(b.parent) if b.parent else -1 for b in BODIES]
    fig, axes = plt.subplots(1, 6, figsize=(15, 3.6))
    for ax, k in zip(axes, np.linspace(0, len(path_i) - 1, 6).astype(int), strict=True):
        for x, colour, label in ((ours[path_i[k]], "tab:blue", "07_01 retargeted"),
                                 (ref[path_j[k]], "tab:red", "IsaacGymEnvs walk")):
            x = x - x[0]
            for b, p in enumerate(parents):
                if p >= 0:
                    ax.plot([x[b, 0], x[p, 0]], [x[b, 2], x[p, 2]], c=colour,
                            label=label if b == 1 else None)
        ax.set_aspect("equal")
        ax.set_xlim(-0.6, 0.6)
        ax.set_ylim(-1.0, 0.8)
        ax.set_title(f"ours {path_i[k]} / ref {path_j[k]}", fontsize=9)
        ax.set_xticks([])
    axes[0].legend(fontsize=7, loc="lower left")
    fig.suptitle("side view (walking direction to the right), root-relative, DTW-aligned")
    fig.tight_layout()
    fig.savefig(out, dpi=80)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--shared", type=Path,
                   default=Path(__file__).resolve().parents[1].parent / "shared" / "data")
    p.add_argument("-o", "--out", type=Path, default=Path("results/retarget"))
    args = p.parse_args()
    motion, report = bvh_to_motion(args.shared / "cmu" / "07_01.bvh")
    ref = with_kinematics(load_motion(args.shared / "isaacgymenvs" / "amp_humanoid_walk.npy"))
    ours = with_kinematics(motion)
    times = np.arange(0.0, ours.duration, 1.0 / ref.fps)
    from motionprior.motion.motion import interpolate

    pose = interpolate(ours, times)
    ours60 = with_kinematics(type(ours)(ours.name, ours.source, ref.fps, False, pose["root_pos"],
                                        pose["root_quat"], pose["joint_pos"]))
    base = heading_of(ref.root_pos) - heading_of(ours60.root_pos)
    bodies = ours60.body_pos
    whole = min((dtw_pose_error(turn(bodies, base + d), ref.body_pos), d)
                for d in np.deg2rad(np.arange(-10, 11)))
    best = (np.inf, 0, len(bodies), 0.0)
    for start in range(0, len(bodies) // 2, 2):
        for end in range(len(bodies), len(bodies) // 2 + start, -2):
            e = dtw_pose_error(turn(bodies[start:end], base + whole[1]), ref.body_pos)
            if e < best[0]:
                best = (e, start, end, whole[1])
    _, start, end, d = best
    seg = turn(bodies[start:end], base + d)
    err, pi, pj = dtw_align(seg, ref.body_pos)
    rel = lambda x: x - x[:, :1]  # noqa: E731
    per_body = np.linalg.norm(rel(seg[pi]) - rel(ref.body_pos[pj]), axis=-1).mean(0)
    args.out.mkdir(parents=True, exist_ok=True)
    picture(seg, ref.body_pos, pi, pj, args.out / "07_01_vs_isaacgymenvs.png")
    result = {
        "dtw_whole_clip_m": whole[0], "dtw_best_segment_m": err,
        "segment_frames_60fps": [start, end], "turn_deg": float(np.rad2deg(base + d)),
        "per_body_m": dict(zip(BODY_NAMES, per_body.round(4).tolist(), strict=True)),
        "speed_mps": {"ours_segment": speed(seg, ref.fps), "ref": speed(ref.body_pos, ref.fps)},
        "steps": {"ours_segment": steps(seg), "ref": steps(ref.body_pos)},
        "duration_s": {"ours_segment": (end - start) / ref.fps, "ref": ref.duration},
        "retarget": {k: v for k, v in vars(report).items() if k != "residual_per_point_m"},
    }
    (args.out / "07_01_vs_isaacgymenvs.json").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
