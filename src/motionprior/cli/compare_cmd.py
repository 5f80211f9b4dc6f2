"""`motionprior compare`: train every (variant, seed) under one budget, evaluate, report."""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

import tyro

from motionprior.eval.report import write_report
from motionprior.motion.errors import MotionFileError
from motionprior.train.config import TrainConfig
from motionprior.train.presets import preset_config

VARIANTS = ("tracking", "amp", "adaptive", "normadv", "hierarchical", "adaptive-hierarchical")


@dataclass(frozen=True)
class CompareArgs:
    variants: str = "tracking,amp,adaptive,hierarchical"
    """Comma-separated variants: tracking, amp, adaptive, normadv, hierarchical,
    adaptive-hierarchical."""
    task: Literal["none", "heading"] = "heading"
    """Task of every run ('heading' is the AMP paper's setting, w_G = w_S = 0.5)."""
    seeds: int = 3
    """Seeds per variant."""
    budget: str = "30m"
    """Per-run budget: wall-clock ('30m', '2h', '90s') or samples ('500k', '5M', '200000');
    'm' is minutes, 'M' millions of samples."""
    motion: str = "walk"
    """The reference clip: pose error is always measured against it."""
    dataset: str | None = None
    """Train on this multi-clip YAML manifest instead of the reference clip (custom data)."""
    reference: tuple[str, ...] = ()
    """Extra reference clips for DTW pose error, e.g. the ProtoMotions walk."""
    out: Path = Path("results/compare/default")
    """Comparison folder: runs/, results.json, report.md, plots."""
    episodes: int = 32
    """Evaluation episodes per final policy."""
    seconds: float = 20.0
    """Evaluation episode cap (s)."""
    num_envs: int = 512
    """Parallel worlds per run."""
    nthread: int = 0
    """Simulation threads per run (0: all usable cores)."""


def parse_budget(text: str) -> tuple[float, int]:
    """(max_minutes, max_samples); the unused one is 0 / a huge number."""
    t = text.strip()
    try:
        if t and t[-1] in "smh":  # lower case: time
            return float(t[:-1]) * {"s": 1 / 60, "m": 1.0, "h": 60.0}[t[-1]], 10**12
        mult = {"k": 10**3, "K": 10**3, "M": 10**6}.get(t[-1:], 1)
        samples = int(float(t[:-1] if mult > 1 else t) * mult)
        if samples <= 0:
            raise ValueError
        return 0.0, samples
    except (ValueError, IndexError):
        raise ValueError(f"budget {text!r}: use e.g. 30m, 2h, 90s, 500k or 200000") from None


def run_config(variant: str, task: str, seed: int, args: CompareArgs) -> TrainConfig:
    heading = task == "heading"
    preset = {
        "tracking": "walk-tracking",
        "amp": "walk-heading" if heading else "walk",
        "adaptive": "walk-heading-adaptive",
        "normadv": "walk-heading-normadv",
        "hierarchical": "walk-heading-hierarchical" if heading else "walk-hierarchical",
        "adaptive-hierarchical": "walk-heading-adaptive-hierarchical",
    }[variant]
    cfg = preset_config(preset)
    if variant == "tracking" and heading:
        cfg = replace(cfg, env=replace(cfg.env, task=replace(cfg.env.task, name="heading")),
                      weighting=replace(cfg.weighting, w_task=0.5, w_style=0.5))
    minutes, samples = parse_budget(args.budget)
    return replace(cfg, motion=args.dataset or args.motion, seed=seed, max_minutes=minutes,
                   max_samples=samples, env=replace(cfg.env, num_envs=args.num_envs,
                                                         nthread=args.nthread))


def main(argv: list[str]) -> int:
    """Train every (variant, seed) with the same budget, one after another, evaluate each final
    policy with the same evaluator, and write report.md, results.json and learning curves.
    Resumable: finished runs are skipped and interrupted ones resumed."""
    from motionprior.train.data import build_library
    from motionprior.train.evaluation import evaluate_checkpoint
    from motionprior.train.run import resume_training, run_training

    args = tyro.cli(CompareArgs, args=argv, prog="motionprior compare", description=main.__doc__)
    variants = [v.strip() for v in args.variants.split(",") if v.strip()]
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        print(f"error: unknown variant(s) {', '.join(unknown)}; choose from "
              f"{', '.join(VARIANTS)}", file=sys.stderr)
        return 2
    try:
        parse_budget(args.budget)
        build_library(args.motion)
        if args.dataset:
            build_library(args.dataset)
    except (ValueError, MotionFileError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.task == "none":
        for v in [v for v in variants if v.startswith("adaptive") or v == "normadv"]:
            rule = "normadv" if v == "normadv" else "adaptive"
            print(f"skipping {v}: {rule} weighting needs a task reward (use --task heading)")
            variants.remove(v)
    args.out.mkdir(parents=True, exist_ok=True)
    results = []
    for variant in variants:
        for seed in range(args.seeds):
            run = args.out / "runs" / f"{variant}-s{seed}"
            done = run / "eval.json"
            if done.exists():
                print(f"{run.name}: finished, skipped")
            else:
                if (run / "last.pt").exists():  # exactly the recorded configuration
                    print(f"{run.name}: resuming")
                    resume_training(run, progress=sys.stdout.isatty())
                else:
                    run_training(run_config(variant, args.task, seed, args), run,
                                 progress=sys.stdout.isatty())
                evaluate_checkpoint(run / "last.pt", args.episodes, args.seconds,
                                    (args.motion, *args.reference), done,
                                    motion_override=args.motion)
            results.append({"variant": variant, "seed": seed, "run": str(run),
                            **json.loads(done.read_text())})
    write_report(args, results)
    print(f"report: {args.out / 'report.md'}")
    return 0
