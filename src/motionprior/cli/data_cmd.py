"""`motionprior data build|stats`: training datasets from manifests of clips."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import tyro

from motionprior import jsonio
from motionprior.motion.errors import MotionFileError


@dataclass(frozen=True)
class BuildArgs:
    """Convert a dataset manifest's clips once (BVH captures retargeted), trim, mirror, split
    and pack them into one .npz; prints a per-clip report. Written only if all went well."""

    manifest: Annotated[tyro.conf.Positional[Path], tyro.conf.arg(metavar="MANIFEST")]
    """Dataset manifest (YAML; see configs/datasets/cmu_walks.yaml)."""
    out: Annotated[Path, tyro.conf.arg(aliases=("-o",))]
    """Output dataset (.npz; its folder must exist)."""
    progress: bool = True
    """Show a progress bar."""


@dataclass(frozen=True)
class StatsArgs:
    """Summarise a built dataset: per split clips, frames, seconds, weights, speed; skipped
    clips; with --clips, the per-clip report of its build."""

    dataset: Annotated[tyro.conf.Positional[Path], tyro.conf.arg(metavar="DATASET.npz")]
    clips: bool = False
    """Also print every clip's row of the build report."""
    json: bool = False
    """Print JSON."""


def _row_text(r: dict) -> str:
    if "skipped" in r:
        return f"  {r['name']}: skipped ({r['skipped']})"
    text = (f"  {r['name']}: {r['frames']} frames, {r['duration_s']} s at {r['fps']} fps, "
            f"{r['speed_mps']} m/s, {r['split']}, weight {r['weight']}"
            f"{', mirrored too' if r['mirror'] else ''}")
    if "retarget" in r:
        t = r["retarget"]
        text += (f"\n    retarget: {t['skeleton']} ({t['unit']}), leg x{t['leg_scale']}, IK "
                 f"residual mean {t['residual_mean_m']:.1e} / max {t['residual_max_m']:.1e} "
                 f"m, largest hinge step {t['max_joint_step_rad']} rad"
                 f"{', first frame dropped' if t['dropped_first_frame'] else ''}")
    text += "".join(f"\n    ! {f}" for f in r["findings"])
    return text


def cmd_build(args: BuildArgs) -> int:
    from rich.progress import Progress

    from motionprior.datasets.build import build
    from motionprior.datasets.manifest import read_dataset_manifest
    from motionprior.motion.dataset import save_dataset

    if args.out.suffix.lower() != ".npz":
        raise MotionFileError(args.out, "output must be a .npz file")
    if not args.out.parent.is_dir():
        raise MotionFileError(args.out, "output folder does not exist")
    manifest = read_dataset_manifest(args.manifest)
    with Progress(disable=not args.progress, transient=True) as bar:
        task = bar.add_task("build", total=len(manifest.clips))
        data = build(manifest, lambda name: bar.update(task, advance=1, description=name))
    save_dataset(data, args.out)
    for r in data.report["clips"]:
        print(_row_text(r))
    print(f"wrote {args.out}: {len(data.motions)} clips "
          f"({sum(s == 'train' for s in data.splits)} train, "
          f"{sum(s == 'test' for s in data.splits)} test)")
    return 0


def cmd_stats(args: StatsArgs) -> int:
    from motionprior.datasets.build import stats
    from motionprior.motion.dataset import load_dataset

    data = load_dataset(args.dataset)
    s = stats(data)
    if args.clips:
        s["clips"] = data.report.get("clips", [])
    if args.json:
        print(jsonio.dumps(s, indent=2))
        return 0
    for split in ("train", "test"):
        t = s[split]
        print(f"{split}: {t['clips']} clips, {t['frames']} frames, {t['seconds']} s, weight "
              f"{t['weight']}, mean speed {t['mean_speed_mps']} m/s")
    for r in s["skipped"]:
        print(_row_text(r))
    for r in s.get("clips", []):
        print(_row_text(r))
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = tyro.extras.subcommand_cli_from_dict(
            {"build": BuildArgs, "stats": StatsArgs}, prog="motionprior data",
            description="Build and inspect training datasets.", args=argv)
    except SystemExit as e:
        return e.code if isinstance(e.code, int) else (0 if e.code is None else 2)
    return cmd_build(args) if isinstance(args, BuildArgs) else cmd_stats(args)
