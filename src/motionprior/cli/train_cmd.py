"""`motionprior train` and `motionprior eval`."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import tyro

from motionprior.errors import InputFileError
from motionprior.train.config import TrainConfig, read_config
from motionprior.train.presets import PRESETS, preset_config, presets_help
from motionprior.train.run import resume_training, run_training


def _split_option(argv: list[str], flag: str) -> tuple[str | None, list[str]]:
    """(value of `flag VALUE` / `flag=VALUE`, the other arguments)."""
    value, rest, i = None, [], 0
    while i < len(argv):
        if argv[i] == flag and i + 1 < len(argv):
            value, i = argv[i + 1], i + 2
            continue
        if argv[i].startswith(flag + "="):
            value = argv[i].split("=", 1)[1]
        else:
            rest.append(argv[i])
        i += 1
    return value, rest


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


def _split_resume(argv: list[str]) -> tuple[Path, list[str], bool, list[str]] | None:
    """`--resume DIR [--override F=V ...] [--no-progress]` -> (dir, overrides, progress,
    anything else)."""
    if "--resume" not in argv and not any(a.startswith("--resume=") for a in argv):
        return None
    run, overrides, progress, rest, i = None, [], True, [], 0
    while i < len(argv):
        a = argv[i]
        if a in ("--resume", "--override") and i + 1 < len(argv):
            if a == "--resume":
                run = Path(argv[i + 1])
            else:
                overrides.append(argv[i + 1])
            i += 2
            continue
        if a.startswith("--resume="):
            run = Path(a.split("=", 1)[1])
        elif a.startswith("--override="):
            overrides.append(a.split("=", 1)[1])
        elif a == "--no-progress":
            progress = False
        else:
            rest.append(a)
        i += 1
    return run, overrides, progress, rest


def train_main(argv: list[str]) -> int:
    """Train a policy. `--preset NAME` picks the starting configuration (listed below); any
    field can then be overridden. `--config FILE.yaml` starts from a saved config instead
    (e.g. a run's config.yaml; strict: unknown keys are errors). `--resume DIR` continues a
    run exactly as recorded; to change a field on resume, say so: `--resume DIR --override
    ppo.learning_rate=1e-4` (recorded in the run's provenance with the iteration where it
    took effect)."""
    preset, rest = _split_option(argv, "--preset")
    config_file, rest = _split_option(rest, "--config")
    preset = preset or "walk"
    if preset not in PRESETS:
        print(f"error: unknown preset {preset!r}; choose from {', '.join(PRESETS)}",
              file=sys.stderr)
        return 2
    resume = _split_resume(rest)
    if resume is not None:
        run, overrides, progress, extra = resume
        if run is None:
            print("error: --resume needs a run folder", file=sys.stderr)
            return 2
        if extra:
            print(f"error: {run}: --resume continues the recorded configuration; to change a "
                  f"field use --override FIELD=VALUE (got {' '.join(extra)})", file=sys.stderr)
            return 2
        try:
            return resume_training(run, tuple(overrides), progress=progress)
        except InputFileError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
    try:
        base = read_config(Path(config_file)) if config_file else preset_config(preset)
    except InputFileError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    args = tyro.cli(RunArgs, args=rest, prog="motionprior train",
                    default=RunArgs(base),
                    description=f"{train_main.__doc__}\n\nPresets:\n{presets_help()}")
    cfg = args.config
    name = Path(config_file).stem if config_file else preset
    out = args.out or Path("runs") / f"{name}-{time.strftime('%Y%m%d-%H%M%S')}"
    try:
        return run_training(cfg, out, progress=args.progress)
    except InputFileError as e:  # bad data or config: caught before the run folder exists
        print(f"error: {e}", file=sys.stderr)
        return 2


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
    seed: int = 1234
    """Seed of the episodes' start times; must differ from the run's `eval_seed` (100 by
    default), which chose best.pt."""
    markdown: bool = False
    """Print the result as a markdown table (what the README's results table is)."""


def eval_main(argv: list[str]) -> int:
    """Evaluate a trained policy deterministically and print a table."""
    from motionprior.train.evaluation import eval_markdown, evaluate_checkpoint

    args = tyro.cli(EvalArgs, args=argv, prog="motionprior eval", description=eval_main.__doc__)
    try:
        result, path = evaluate_checkpoint(args.target, args.episodes, args.seconds,
                                           args.reference, args.out, seed=args.seed)
    except (InputFileError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.markdown:
        print(eval_markdown(result), end="")
        return 0
    print(f"{'metric':<34} value")
    rows = {k: v for k, v in result.items() if k not in ("provenance", "walking")}
    rows.update({f"walking/{k}": v for k, v in result.get("walking", {}).items()})
    for k, v in rows.items():
        print(f"{k:<34} {v:.4f}" if isinstance(v, float) else f"{k:<34} {v}")
    print(f"wrote {path}")
    return 0
