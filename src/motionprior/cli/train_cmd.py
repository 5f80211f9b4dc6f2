"""`motionprior train` and `motionprior eval`."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Annotated, Literal

import tyro

from motionprior.amp.weighting import WeightingConfig
from motionprior.env.imitation import EnvConfig
from motionprior.env.tasks import TaskConfig
from motionprior.motion.errors import MotionFileError
from motionprior.rl.trainer import TrainConfig, config_from_yaml
from motionprior.rl.training import build_library, run_training

Preset = Literal["walk", "walk-heading", "walk-tracking", "walk-hierarchical",
                 "walk-heading-adaptive", "walk-heading-hierarchical",
                 "walk-heading-adaptive-hierarchical"]


def preset_config(name: str) -> TrainConfig:
    """The named starting configuration; every field stays overridable on the CLI."""
    heading = "heading" in name
    cfg = TrainConfig(
        motion="walk",
        reward="tracking" if name == "walk-tracking" else "amp",
        variant="hierarchical" if "hierarchical" in name else "amp",
        env=EnvConfig(task=TaskConfig(name="heading" if heading else "none")),
        weighting=WeightingConfig(
            rule="adaptive" if "adaptive" in name else "fixed",
            w_task=0.5 if heading else 0.0, w_style=0.5 if heading else 1.0),
    )
    if "adaptive" in name:  # (1-a) w_G r_G + a w_S r_S at a=0.5 matches the fixed 0.5/0.5
        cfg = replace(cfg, weighting=replace(cfg.weighting, w_task=1.0, w_style=1.0))
    if name == "walk-tracking":
        cfg = replace(cfg, weighting=WeightingConfig(rule="fixed", w_task=0.0, w_style=1.0))
    return cfg


def _split_preset(argv: list[str]) -> tuple[str, list[str]]:
    preset, rest, i = "walk", [], 0
    while i < len(argv):
        if argv[i] == "--preset" and i + 1 < len(argv):
            preset, i = argv[i + 1], i + 2
            continue
        if argv[i].startswith("--preset="):
            preset = argv[i].split("=", 1)[1]
        else:
            rest.append(argv[i])
        i += 1
    return preset, rest


@dataclass(frozen=True)
class RunArgs:
    config: Annotated[TrainConfig, tyro.conf.arg(name="")]
    """Training configuration."""
    out: Path | None = None
    """Run folder (default: runs/PRESET-TIMESTAMP)."""
    resume: Path | None = None
    """Continue the run in this folder exactly where its last checkpoint left off."""
    progress: bool = True
    """Show a progress bar."""


def train_main(argv: list[str]) -> int:
    """Train a policy. `--preset NAME` picks the starting configuration (walk, walk-heading,
    walk-tracking, walk-hierarchical, walk-heading-adaptive, walk-heading-hierarchical,
    walk-heading-adaptive-hierarchical); any field can then be overridden."""
    preset, rest = _split_preset(argv)
    if preset not in Preset.__args__:
        print(f"error: unknown preset {preset!r}; choose from {', '.join(Preset.__args__)}",
              file=sys.stderr)
        return 2
    if "--resume" in rest:
        run = Path(rest[rest.index("--resume") + 1])
        cfg_file = run / "config.yaml"
        if not cfg_file.exists():
            print(f"error: {cfg_file}: no config.yaml in the run folder", file=sys.stderr)
            return 2
        cfg = config_from_yaml(cfg_file.read_text())
        progress = "--no-progress" not in rest
        return run_training(cfg, run, resume=True, progress=progress)
    args = tyro.cli(RunArgs, args=rest, prog="motionprior train",
                    default=RunArgs(preset_config(preset)), description=train_main.__doc__)
    cfg = args.config
    if cfg.weighting.rule != "fixed" and cfg.env.task.name == "none":
        print(f"error: {cfg.weighting.rule} weighting needs a task reward: use a heading preset "
              "(--env.task.name heading) or --weighting.rule fixed", file=sys.stderr)
        return 2
    out = args.out or Path("runs") / f"{preset}-{time.strftime('%Y%m%d-%H%M%S')}"
    try:
        build_library(cfg.motion)  # validate the data before creating the run folder
    except MotionFileError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return run_training(cfg, out, resume=False, progress=args.progress)


@dataclass(frozen=True)
class EvalArgs:
    target: tyro.conf.Positional[Path]
    """A run folder (uses its best checkpoint, else last) or a checkpoint file."""
    episodes: int = 32
    """Number of evaluation episodes."""
    seconds: float = 20.0
    """Episode cap in seconds (the AMP paper uses 20 s)."""
    reference: tuple[str, ...] = ()
    """Extra reference clips (files or built-in names) for DTW pose error."""
    out: Path | None = None
    """Where to write the JSON (default: next to the checkpoint)."""


def eval_main(argv: list[str]) -> int:
    """Evaluate a trained policy deterministically and print a table."""
    from motionprior.rl.training import evaluate_checkpoint

    args = tyro.cli(EvalArgs, args=argv, prog="motionprior eval", description=eval_main.__doc__)
    try:
        result, path = evaluate_checkpoint(args.target, args.episodes, args.seconds,
                                           args.reference, args.out)
    except MotionFileError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"{'metric':<34} value")
    for k, v in result.items():
        print(f"{k:<34} {v:.4f}" if isinstance(v, float) else f"{k:<34} {v}")
    print(f"wrote {path}")
    return 0
