"""`motionprior motion list|info|convert` and `motionprior pose-error`.

Bad clips raise MotionFileError, which the dispatcher (cli/main.py) prints as one line,
"error: PATH: problem", with exit status 2.
"""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Annotated, Literal

import tyro

from motionprior import jsonio
from motionprior.motion.errors import MotionFileError
from motionprior.motion.motion import Motion


@dataclass(frozen=True)
class ListArgs:
    """List clips: the built-in ones, or every clip file under FOLDER."""

    folder: Annotated[tyro.conf.Positional[Path | None], tyro.conf.arg(metavar="[FOLDER]")] = None
    """Folder to search recursively for .txt/.npy/.npz clips and .bvh captures (default: the
    built-in clips)."""


@dataclass(frozen=True)
class InfoArgs:
    """Summary, health report and (for poselib files) the conversion floor of one clip."""

    clip: Annotated[tyro.conf.Positional[str], tyro.conf.arg(metavar="FILE|NAME")]
    """Clip file (.txt DeepMimic, .npy poselib, .npz motionprior; captures, retargeted: .bvh,
    AMASS .npz) or built-in name (walk)."""
    json: bool = False
    """Print the report as JSON instead of text."""
    scale: float | None = None
    """BVH: metres per file unit (default: detected from the skeleton's leg length)."""
    body_model: Path | None = None
    """AMASS .npz input: the SMPL-H / SMPL-X body model (.npz) its betas refer to."""


@dataclass(frozen=True)
class ConvertArgs:
    """Convert a clip to the motionprior .npz format, applying only the fixes asked for.

    Fixes run in the order dedup, clamp-limits, trim-loop, ground and are recorded in the
    output's `fixes`. The output is written (atomically) only after everything succeeded.
    """

    src: Annotated[tyro.conf.Positional[str], tyro.conf.arg(metavar="IN")]
    """Input clip file or built-in name."""
    out: Annotated[tyro.conf.Positional[Path], tyro.conf.arg(metavar="OUT.npz")]
    """Output file; must end in .npz and its folder must exist."""
    dedup: bool = False
    """Drop frames repeating the previous pose; fps is recomputed from the kept frames."""
    ground: Literal["clip", "frame"] | None = None
    """Shift root height so the lowest foot point is 0: once for the clip, or every frame."""
    trim_loop: bool = False
    """Cut to the best loop (last frame matches the new first frame) and mark it looping."""
    clamp_limits: bool = False
    """Clip hinge angles into the character's joint ranges."""
    scale: float | None = None
    """BVH: metres per file unit (default: detected from the skeleton's leg length)."""
    body_model: Path | None = None
    """AMASS .npz input: the SMPL-H / SMPL-X body model (.npz) its betas refer to."""


@dataclass(frozen=True)
class PoseErrorArgs:
    """AMP pose error (metres, Eq. 10: root-relative body positions) of PRED against REF.

    Phase-robust DTW (the evaluator's): REF is resampled to 4x PRED's frame rate; a looping
    (or closing) REF is tiled, any other is matched by segments of PRED half as long as REF;
    each frame of PRED is matched to one sample of REF, advancing 0.5-2x REF's speed. Headings
    are aligned by default (each frame in its heading frame); --world keeps the paper's world
    axes. Also printed: the time-aligned error over the common prefix at PRED's frame times.
    """

    pred: Annotated[tyro.conf.Positional[str], tyro.conf.arg(metavar="PRED")]
    """Predicted clip: file or built-in name; captures (BVH, AMASS) are retargeted."""
    ref: Annotated[tyro.conf.Positional[str], tyro.conf.arg(metavar="REF")]
    """Reference clip: file or built-in name; captures (BVH, AMASS) are retargeted."""
    world: bool = False
    """Compare in world axes (the AMP paper's formula as written) instead of aligning each
    frame's heading: two captures facing different ways then differ by their facing."""
    json: bool = False
    """Print the result as JSON."""
    body_model: Path | None = None
    """AMASS .npz input: the SMPL-H / SMPL-X body model (.npz) its betas refer to."""


# --------------------------------------------------------------------------- helpers


def _run_tyro(fn, argv: list[str]) -> object | int:
    """Parse with tyro; --help and usage errors exit through SystemExit, returned as a code."""
    try:
        return fn(argv)
    except SystemExit as e:
        return e.code if isinstance(e.code, int) else (0 if e.code is None else 2)


def _fk(motion: Motion) -> Motion:
    from motionprior.sim.kinematics import with_kinematics

    return motion if motion.body_pos is not None else with_kinematics(motion)


def _is_poselib(path: Path) -> bool:
    return path.suffix.lower() == ".npy"


def _fmt_clip_row(name: str, frames: object, fps: object, dur: object, loop: object) -> str:
    return f"{name:<42} {frames!s:>6} {fps!s:>8} {dur!s:>9} {loop!s:>5}"


# --------------------------------------------------------------------------- list / info


def cmd_list(args: ListArgs) -> int:
    from motionprior.motion.io import list_clips

    entries = list_clips(args.folder)
    print(_fmt_clip_row("name", "frames", "fps", "duration", "loop"))
    for e in entries:
        if e.error is None:
            print(_fmt_clip_row(e.name, e.frames, f"{e.fps:.2f}", f"{e.duration:.2f} s",
                                "yes" if e.loop else "no"))
    bad = [e for e in entries if e.error is not None]
    if bad:
        print("\nnot loadable:")
        for e in bad:
            print(f"  {e.name}: {e.error}")
    return 0


def info_report(clip: str, scale: float | None = None,
                body_model: Path | None = None) -> dict[str, object]:
    """Everything `motion info` prints, as a JSON-able dict."""
    from motionprior.motion import health
    from motionprior.motion.io import resolve_motion
    from motionprior.retarget.load import load_clip

    path = resolve_motion(clip)
    motion, retarget = load_clip(path, scale, body_model)
    motion = _fk(motion)
    report = {"summary": motion.summary(), "health": health.inspect(motion)}
    report["findings"] = health.findings(report["health"], motion.fps)
    if retarget is not None:
        report["retarget"] = asdict(retarget)
    if _is_poselib(path):
        from motionprior.eval.floor import conversion_floor

        report["conversion_floor"] = conversion_floor(path)
    return report


def _print_info(r: dict[str, object]) -> None:
    s = r["summary"]
    print(f"{s['name']}  ({s['source']})")
    print(f"  {s['frames']} frames at {s['fps']} fps, {s['duration_s']} s, "
          f"{'looping' if s['loop'] else 'not looping'}")
    lo, hi = s["root_height_m"]
    print(f"  mean root speed {s['mean_root_speed_mps']} m/s, root height {lo}..{hi} m")
    print(f"  fixes applied: {', '.join(s['fixes']) or 'none'}")
    h = r["health"]
    d, g, lp = h["duplicates"], h["ground"], h["loop"]
    print("health:")
    print(f"  duplicated frames: {d['count']} ({d['unique_poses']} distinct poses"
          f"{', every pose stored twice' if d['every_pose_twice'] else ''})")
    print(f"  lowest foot point: min {g['min_m']:+.4f} m, max {g['max_m']:+.4f} m, first "
          f"{g['first_m']:+.4f} m, last {g['last_m']:+.4f} m")
    line = f"  loop: last->first {lp['last_to_first_m']:.4f} m"
    if not lp["loops"]:
        line += (f"; best loop start frame {lp['best_start_frame']} "
                 f"({lp['best_start_m']:.4f} m from the last frame)")
    print(line)
    print(f"  joint-limit violations: {len(h['joint_limits']) or 'none'}")
    for name, v in h["joint_limits"].items():
        print(f"    {name}: {v['max_excess_rad']} rad beyond, {v['frames']} frames")
    print(f"  angle wraps: {h['angle_wraps'] or 'none'}")
    for f in r["findings"]:
        print(f"  ! {f}")
    if "retarget" in r:
        t = r["retarget"]
        print(f"retarget: {t['source_skeleton']} skeleton, unit {t['unit']} "
              f"({t['metres_per_unit']:.5g} m), {t['up_axis']} up, leg {t['source_leg_m']:.3f} m "
              f"scaled by {t['leg_scale']:.3f}"
              f"{'; first frame dropped (a calibration pose)' if t['dropped_first_frame'] else ''}")
        print(f"  IK residual to the targets: mean {t['residual_mean_m']:.2g} m, max "
              f"{t['residual_max_m']:.2g} m; source key points vs humanoid28's proportions: "
              f"mean {t['proportion_mean_m']:.3f} m, max {t['proportion_max_m']:.3f} m")
        print(f"  largest hinge step between frames {t['max_joint_step_rad']:.3f} rad "
              f"({t['max_joint_step_joint']}; 99th percentile {t['p99_joint_step_rad']:.3f})")
    if "conversion_floor" in r:
        c = r["conversion_floor"]
        print(f"conversion floor (file FK vs humanoid28 FK): mean {c['mean_m']:.3g} m, "
              f"max {c['max_m']:.3g} m per frame")


def cmd_info(args: InfoArgs) -> int:
    report = info_report(args.clip, args.scale, args.body_model)
    if args.json:
        print(jsonio.dumps(report, indent=2))
    else:
        _print_info(report)
    return 0


# --------------------------------------------------------------------------- convert


def convert(args: ConvertArgs) -> Motion:
    """Load, fix and validate; returns the motion to write (nothing is written here)."""
    from motionprior.motion import health
    from motionprior.motion.io import resolve_motion
    from motionprior.retarget.load import load_clip

    out = args.out
    if out.suffix.lower() != ".npz":
        raise MotionFileError(out, "output must be a .npz file")
    if not out.parent.is_dir():
        raise MotionFileError(out, "output folder does not exist")
    src = resolve_motion(args.src)
    motion, _ = load_clip(src, args.scale, args.body_model)
    steps = []
    if args.dedup:
        steps.append(("--dedup", health.dedup))
    if args.clamp_limits:
        steps.append(("--clamp-limits", health.clamp_limits))
    if args.trim_loop:
        steps.append(("--trim-loop", lambda m: health.trim_loop(_fk(m))))
    if args.ground is not None:
        steps.append(("--ground", lambda m: health.ground(_fk(m), args.ground)))
    for flag, fix in steps:
        try:
            motion = fix(motion)
        except ValueError as e:  # e.g. dedup of a clip that is one pose
            raise MotionFileError(src, f"{flag}: {e}") from None
    return motion.with_frames()  # FK is not stored


def cmd_convert(args: ConvertArgs) -> int:
    from motionprior.motion.npz import save_npz

    motion = convert(args)
    save_npz(motion, args.out)
    print(f"wrote {args.out}: {motion.num_frames} frames at {motion.fps:.4g} fps, "
          f"loop {'yes' if motion.loop else 'no'}, fixes: {', '.join(motion.fixes) or 'none'}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """`motionprior motion SUBCOMMAND ...`."""
    argv = list(sys.argv[1:] if argv is None else argv)
    from motionprior.cli.export_cmd import ExportArgs, export

    args = _run_tyro(lambda a: tyro.extras.subcommand_cli_from_dict(
        {"list": ListArgs, "info": InfoArgs, "convert": ConvertArgs, "export": ExportArgs},
        prog="motionprior motion",
        description="List, inspect, convert and export motion clips.", args=a), argv)
    if isinstance(args, int):
        return args
    if isinstance(args, ExportArgs):
        print(export(args))
        return 0
    if isinstance(args, ListArgs):
        return cmd_list(args)
    if isinstance(args, InfoArgs):
        return cmd_info(args)
    return cmd_convert(args)


# --------------------------------------------------------------------------- pose-error


def pose_errors(pred: Motion, ref: Motion, world: bool = False) -> dict[str, object]:
    """`reference_error` of PRED against REF, and the time-aligned error over the common
    prefix at PRED's frame times; both in the heading frame unless `world`."""
    from motionprior.motion.motion import resample
    from motionprior.motion.pose_error import (
        local,
        pose_error_per_frame,
        prepare_reference,
        reference_error,
    )

    same_rate = abs(ref.fps - pred.fps) <= 1e-6 * pred.fps
    pred_k, ref_k = _fk(pred), _fk(ref)
    ref_at = ref_k if same_rate else _fk(resample(ref, pred.fps))
    n = min(pred_k.num_frames, ref_at.num_frames)
    frame = (lambda x: x) if world else local
    per_frame = pose_error_per_frame(frame(pred_k.body_pos[:n]), frame(ref_at.body_pos[:n]))
    reference = prepare_reference(ref_k.body_pos, ref.fps, ref.loop, pred.fps, ref.name)
    return {
        "pred": pred.name, "ref": ref.name, "fps": pred.fps,
        "frame": "world axes" if world else "heading frame",
        "dtw_m": reference_error(pred_k.body_pos, reference, heading=not world),
        "ref_matched": reference.scheme,
        "time_aligned_m": float(per_frame.mean()), "time_aligned_max_m": float(per_frame.max()),
        "ref_resampled": not same_rate, "aligned_frames": n,
    }


def pose_error_main(argv: list[str] | None = None) -> int:
    """`motionprior pose-error PRED REF [--dtw]`."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = _run_tyro(lambda a: tyro.cli(PoseErrorArgs, prog="motionprior pose-error", args=a),
                     argv)
    if isinstance(args, int):
        return args
    from motionprior.retarget.load import load_clip

    pred, ref = (load_clip(c, body_model=args.body_model)[0] for c in (args.pred, args.ref))
    r = pose_errors(pred, ref, args.world)
    if args.json:
        print(jsonio.dumps(r, indent=2))
        return 0
    note = f", REF resampled to {r['fps']:.4g} fps" if r["ref_resampled"] else ""
    print(f"pose error ({r['frame']}), phase-robust DTW: {r['dtw_m']:.6f} m (REF "
          f"{r['ref_matched']})")
    print(f"time-aligned pose error ({r['frame']}): {r['time_aligned_m']:.6f} m (max frame "
          f"{r['time_aligned_max_m']:.6f} m, {r['aligned_frames']} common frames{note})")
    if not args.world:
        print("headings aligned: each frame turned so its hips face +y (--world: world axes)")
    return 0
