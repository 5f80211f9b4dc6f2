"""External check of the BVH retarget: CMU 07_01 (one of IsaacGymEnvs' six source captures
of its walk) retargeted onto humanoid28, against IsaacGymEnvs' amp_humanoid_walk.npy.

    python scripts/retarget_check.py [--shared ../shared/data] [-o results/retarget]

Both clips on humanoid28 (the poselib file converts exactly: same skeleton), scored by the
evaluator's own match (`motion.pose_error.reference_match`: heading frame, the reference
resampled to 4x our 120 fps and matched by segments, since it does not close). Reports the
pose error over our whole clip and over its best stretch of at least half the clip (the
capture starts from standing; the reference is a walking cycle) from the per-frame matched
errors, per-body errors along the match, speeds and step counts, and writes a side-by-side
side-view picture of six matched frames.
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
from motionprior.motion.pose_error import (  # noqa: E402
    local,
    prepare_reference,
    reference_match,
)
from motionprior.retarget.bvh_import import bvh_to_motion  # noqa: E402
from motionprior.sim.kinematics import with_kinematics  # noqa: E402


def steps(bodies: np.ndarray) -> int:
    """Foot crossings along the walking direction (one per step)."""
    fwd = bodies[-1, 0, :2] - bodies[0, 0, :2]
    fwd /= np.linalg.norm(fwd)
    gap = (bodies[:, BODY_NAMES.index("left_foot"), :2]
           - bodies[:, BODY_NAMES.index("right_foot"), :2]) @ fwd
    return int(np.count_nonzero(np.diff(np.sign(gap))))


def speed(bodies: np.ndarray, fps: float) -> float:
    return float(np.linalg.norm(bodies[-1, 0, :2] - bodies[0, 0, :2]) / ((len(bodies) - 1) / fps))


def picture(ours: np.ndarray, ref: np.ndarray, out: Path) -> None:
    """Six matched frames side by side (heading frame: the walking direction is along x)."""
    parents = [BODY_NAMES.index(b.parent) if b.parent else -1 for b in BODIES]
    fig, axes = plt.subplots(1, 6, figsize=(15, 3.6))
    for ax, k in zip(axes, np.linspace(0, len(ours) - 1, 6).astype(int), strict=True):
        for x, colour, label in ((ours[k], "tab:blue", "07_01 retargeted"),
                                 (ref[k], "tab:red", "IsaacGymEnvs walk")):
            for b, p in enumerate(parents):
                if p >= 0:
                    ax.plot([x[b, 0], x[p, 0]], [x[b, 2], x[p, 2]], c=colour,
                            label=label if b == 1 else None)
        ax.set_aspect("equal")
        ax.set_xlim(-0.6, 0.6)
        ax.set_ylim(-1.0, 0.8)
        ax.set_title(f"frame {k}", fontsize=9)
        ax.set_xticks([])
    axes[0].legend(fontsize=7, loc="lower left")
    fig.suptitle("side view, heading frame, root-relative, matched as the evaluator matches")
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
    reference = prepare_reference(ref.body_pos, ref.fps, ref.loop, ours.fps, "isaacgymenvs")
    errors, index = reference_match(ours.body_pos, reference)
    n = len(errors)
    sums = np.concatenate([[0.0], np.cumsum(errors)])
    start, end = min(((a, b) for a in range(n // 2 + 1) for b in range(a + n // 2, n + 1)),
                     key=lambda w: (sums[w[1]] - sums[w[0]]) / (w[1] - w[0]))
    seg, matched = local(ours.body_pos)[start:end], reference.heading[index[start:end]]
    per_body = np.linalg.norm(seg - matched, axis=-1).mean(0)
    world = ours.body_pos[start:end]
    args.out.mkdir(parents=True, exist_ok=True)
    picture(seg, matched, args.out / "07_01_vs_isaacgymenvs.png")
    result = {
        "measure": "reference_match, heading frame (evaluator 2)",
        "reference_matched": reference.scheme,
        "dtw_whole_clip_m": float(errors.mean()),
        "dtw_best_segment_m": float(errors[start:end].mean()),
        "segment_frames_120fps": [start, end],
        "per_body_m": dict(zip(BODY_NAMES, per_body.round(4).tolist(), strict=True)),
        "speed_mps": {"ours_segment": speed(world, ours.fps),
                      "ref": speed(ref.body_pos, ref.fps)},
        "steps": {"ours_segment": steps(world), "ref": steps(ref.body_pos)},
        "duration_s": {"ours_segment": (end - start) / ours.fps, "ref": ref.duration},
        "retarget": {k: v for k, v in vars(report).items() if k != "residual_per_point_m"},
    }
    (args.out / "07_01_vs_isaacgymenvs.json").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
