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
from motionprior.train.config import UNBOUNDED_SAMPLES, TrainConfig
from motionprior.train.presets import preset_config

VARIANTS = ("tracking", "amp", "adaptive", "normadv", "hierarchical", "adaptive-hierarchical",
            "amp-data", "amp-mirror", "amp-notask", "add")


@dataclass(frozen=True)
class CompareArgs:
    variants: str = "tracking,amp,adaptive,hierarchical"
    """Comma-separated variants: tracking, amp, adaptive, normadv, hierarchical,
    adaptive-hierarchical, amp-data (amp trained on --dataset), amp-mirror (amp on the walk
    and its mirror), amp-notask (amp without a task, whatever --task), add (the tracking
    reference scored by an adversarial differential discriminator)."""
    task: Literal["none", "heading", "walking"] = "heading"
    """Task of every AMP run: 'heading' (the AMP paper's setting, w_G = w_S = 0.5; a new
    direction and speed now and then) or 'walking' (the same task with its command drawn once
    per episode, never changed: walking as the task). The tracking and add arms have none:
    their reference fixes the path."""
    seeds: int = 3
    """Seeds per variant."""
    tracking_seeds: int = 0
    """Seeds of the tracking arm, the floor (0: --seeds): its own spread is small."""
    design: Path | None = None
    """A markdown file with the comparison's design, fixed before its first run: its text
    heads the report."""
    first_seed: int = 0
    """Seed of each variant's first run (runs are named VARIANT-sSEED)."""
    budget: str = "30m"
    """Per-run budget: wall-clock ('30m', '2h', '90s') or samples ('500k', '5M', '200000');
    'm' is minutes, 'M' millions of samples."""
    motion: str = "walk"
    """The reference clip: pose error is always measured against it."""
    dataset: str | None = None
    """The custom data of the amp-data arm: a built dataset (.npz) or a YAML manifest of
    clips. Every arm is evaluated against --motion and the references."""
    reference: tuple[str, ...] = ()
    """Extra reference clips for DTW pose error; the first is the primary metric (e.g. the
    ProtoMotions walk)."""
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
    commit: bool = False
    """git-commit each finished run's small artifacts (config, metrics, evaluations,
    provenance, policy.pt from best.pt, final_policy.pt from last.pt) and the report, so a
    fresh clone continues with the rest."""
    report_only: bool = False
    """Train nothing: write the report from the finished runs (listing the remaining ones)."""
    reevaluate: bool = False
    """Train nothing: re-score finished runs whose evaluations predate the current evaluator,
    from their committed final policies, and evaluate runs whose training finished without an
    evaluation (with --commit, each run is committed as it is done)."""
    noise_from: tuple[Path, ...] = ()
    """Other comparison folders in the same setting whose runs kept final checkpoints: their
    evaluation-seed and checkpoint parts join this comparison's noise budget."""


FINAL_POLICY = "final_policy.pt"
"""A finished run's last.pt as a slim policy: what eval.json measured."""

PLAYBACK = "playback.json"
"""The training clip played back (`playback`), kept beside the report: it costs minutes."""


def parse_budget(text: str) -> tuple[float, int]:
    """(max_minutes, max_samples); the unused one is 0 / a huge number."""
    t = text.strip()
    try:
        if t and t[-1] in "smh":  # lower case: time
            return float(t[:-1]) * {"s": 1 / 60, "m": 1.0, "h": 60.0}[t[-1]], UNBOUNDED_SAMPLES
        mult = {"k": 10**3, "K": 10**3, "M": 10**6}.get(t[-1:], 1)
        samples = int(float(t[:-1] if mult > 1 else t) * mult)
        if samples <= 0:
            raise ValueError
        return 0.0, samples
    except (ValueError, IndexError):
        raise ValueError(f"budget {text!r}: use e.g. 30m, 2h, 90s, 500k or 200000") from None


MIRROR_DATASET = "data/datasets/walk_mirror.yaml"
"""The amp-mirror arm's data, in the package: the built-in walk and its exact mirror."""


def run_config(variant: str, task: str, seed: int, args: CompareArgs) -> TrainConfig:
    from importlib.resources import files

    heading = task in ("heading", "walking")
    preset = {
        "tracking": "walk-tracking",
        "add": "walk-add",
        "amp": "walk-heading" if heading else "walk",
        "adaptive": "walk-heading-adaptive",
        "normadv": "walk-heading-normadv",
        "hierarchical": "walk-heading-hierarchical" if heading else "walk-hierarchical",
        "adaptive-hierarchical": "walk-heading-adaptive-hierarchical",
        "amp-data": "walk-heading" if heading else "walk",
        "amp-mirror": "walk-heading" if heading else "walk",
        "amp-notask": "walk",
    }[variant]
    # tracking and add stay on their clip without a task: their reference keeps the clip's
    # heading (as DeepMimic's does), so a heading command would contradict it
    cfg = preset_config(preset)
    if task == "walking" and cfg.env.task.name == "heading":
        cfg = replace(cfg, env=replace(cfg.env, task=replace(cfg.env.task, resample_prob=0.0)))
    minutes, samples = parse_budget(args.budget)
    motion = {"amp-data": args.dataset,
              "amp-mirror": str(files("motionprior") / MIRROR_DATASET)}.get(variant, args.motion)
    return replace(cfg, motion=motion, seed=seed, max_minutes=minutes,
                   max_samples=samples, env=replace(cfg.env, num_envs=args.num_envs,
                                                         nthread=args.nthread))


def _git(git: list[str], *args: str):
    """Run a git command, waiting out another git command that holds the index."""
    import subprocess
    import time

    for attempt in range(10):
        done = subprocess.run([*git, *args], capture_output=True, text=True)
        if done.returncode == 0 or "index.lock" not in done.stderr:
            return done
        time.sleep(1.0 + attempt)
    return done


def git_commit(paths: list[Path], message: str) -> None:
    """Commit `paths` (git's ignore rules keep checkpoints out) in their repository. A failure
    is a warning: the finished run stays on disk and the comparison goes on."""
    import subprocess

    where = paths[0].resolve().parent
    top = subprocess.run(["git", "-C", str(where), "rev-parse", "--show-toplevel"],
                         capture_output=True, text=True)
    if top.returncode != 0:
        raise ValueError(f"--commit: {where} is not inside a git repository")
    git, files = ["git", "-C", top.stdout.strip()], list(map(str, paths))
    done = _git(git, "add", "--", *files)
    if done.returncode == 0:
        done = _git(git, "commit", "-q", "-m", message, "--", *files)
    if done.returncode != 0 and "nothing" not in done.stdout + done.stderr:
        print(f"warning: committing {paths[0]} failed ({done.stderr.strip()}); commit it by "
              "hand", file=sys.stderr)


def trained(run: Path) -> bool:
    """The run's last.pt reached its sample budget (its training is over)."""
    from motionprior.train.checkpoint import load_policy

    if not (run / "last.pt").exists():
        return False
    cfg, state, _ = load_policy(run / "last.pt")
    return state["trainer"]["samples"] >= cfg.max_samples


def run_plan(args: CompareArgs, variants: list[str]) -> list[tuple[int, str]]:
    """(seed, variant) in training order: seed-major, so that a comparison interrupted between
    sittings has every arm at the same number of seeds; tracking only on its first
    `tracking_seeds` seeds."""
    last = {"tracking": args.tracking_seeds or args.seeds}
    return [(seed, v) for i, seed in enumerate(range(args.first_seed,
                                                     args.first_seed + args.seeds))
            for v in variants if i < last.get(v, args.seeds)]


def _validate(args: CompareArgs, variants: list[str]) -> str | None:
    """The first problem with the arguments, as an error line, or None."""
    from motionprior.train.data import build_library

    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        return f"unknown variant(s) {', '.join(unknown)}; choose from {', '.join(VARIANTS)}"
    if ("amp-data" in variants) != (args.dataset is not None):
        return ("the amp-data arm needs --dataset, and --dataset is only for it"
                if "amp-data" in variants else "--dataset is the data of the amp-data arm; "
                "add amp-data to --variants")
    if args.tracking_seeds < 0 or args.tracking_seeds > args.seeds:
        return f"--tracking-seeds must be 0 to --seeds ({args.seeds}), got {args.tracking_seeds}"
    if args.design is not None and not args.design.is_file():
        return f"{args.design}: design file not found"
    try:
        parse_budget(args.budget)
        if not (args.report_only or args.reevaluate):  # runs' artifacts, not the clips
            build_library(args.motion)
            if args.dataset:
                build_library(args.dataset)
    except (ValueError, MotionFileError) as e:
        return str(e)
    return None


def main(argv: list[str]) -> int:
    """Train every (variant, seed) with the same budget, one after another, evaluate each final
    policy with the same evaluator (`train.final_eval`), and write report.md, results.json
    and learning curves. Resumable: finished runs (an eval.json) are skipped, interrupted ones
    resumed from last.pt where this machine has it, else restarted."""
    from motionprior.eval.policy_eval import EVALUATOR
    from motionprior.train.checkpoint import export_policy
    from motionprior.train.final_eval import evaluate_run, read_run
    from motionprior.train.run import resume_training, run_training

    args = tyro.cli(CompareArgs, args=argv, prog="motionprior compare", description=main.__doc__)
    variants = [v.strip() for v in args.variants.split(",") if v.strip()]
    problem = _validate(args, variants)
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return 2
    if args.task == "none":
        for v in [v for v in variants if v.startswith("adaptive") or v == "normadv"]:
            rule = "normadv" if v == "normadv" else "adaptive"
            print(f"skipping {v}: {rule} weighting needs a task reward (use --task heading)")
            variants.remove(v)
    args.out.mkdir(parents=True, exist_ok=True)
    references = (args.motion, *args.reference)
    results, remaining = [], []
    for seed, variant in run_plan(args, variants):
        run = args.out / "runs" / f"{variant}-s{seed}"
        done = run / "eval.json"
        if done.exists():
            if args.reevaluate and json.loads(done.read_text()).get("evaluator") != EVALUATOR:
                print(f"{run.name}: re-evaluating {FINAL_POLICY}", flush=True)
                evaluate_run(run, run / FINAL_POLICY, args.episodes, args.seconds, references,
                             motion_override=args.motion)
                (run / "eval_best.json").unlink(missing_ok=True)  # an older evaluator's
                if args.commit:
                    git_commit([run], f"compare {args.out.name}: {run.name} re-evaluated "
                               f"(evaluator {EVALUATOR})")
            else:
                print(f"{run.name}: finished, skipped")
        elif args.report_only or (args.reevaluate and not trained(run)):
            remaining.append(run.name)
            continue
        else:
            if args.reevaluate:  # trained (elsewhere), not yet evaluated
                print(f"{run.name}: trained, evaluating", flush=True)
            elif (run / "last.pt").exists():  # exactly the recorded configuration
                print(f"{run.name}: resuming")
                resume_training(run, progress=sys.stdout.isatty())
            else:
                run_training(run_config(variant, args.task, seed, args), run,
                             progress=sys.stdout.isatty())
            evaluate_run(run, run / "last.pt", args.episodes, args.seconds, references,
                         motion_override=args.motion)
            # the evaluated policy, small enough to commit (policy.pt is best.pt's)
            export_policy(run / "last.pt", run / FINAL_POLICY)
            if args.commit:
                git_commit([run], f"compare {args.out.name}: {run.name} "
                           + ("evaluated" if args.reevaluate else "finished"))
        results.append({"variant": variant, "seed": seed, "run": str(run), **read_run(run)})
    # runs named VARIANT-sSEED like this comparison's, kept out of its arms
    borrowed = [{"variant": r.name.rsplit("-s", 1)[0], "seed": int(r.name.rsplit("-s", 1)[1]),
                 "run": str(r), **read_run(r)} for folder in args.noise_from
                for r in sorted((folder / "runs").glob("*-s*")) if (r / "eval.json").exists()]
    if results:
        written = write_report(args, results, tuple(remaining),
                               playback(args, results, references), borrowed)
        print(f"report: {args.out / 'report.md'}")
        if args.commit and not args.report_only:
            git_commit(written + [p for p in [args.out / PLAYBACK] if p.exists()],
                       f"compare {args.out.name}: report")
    else:
        print("no finished run to report yet")
    return 0


def playback(args: CompareArgs, results: list[dict], references: tuple[str, ...]
             ) -> dict | None:
    """The pose errors of the training clip played back (no physics) from the evaluation's
    starts, under amp's env config: what a perfect imitator would score against each reference.
    Read from PLAYBACK when it was computed for these inputs, else computed and written there;
    None without an amp run, or (with a note) when a reference cannot be read."""
    from motionprior import jsonio
    from motionprior.train.evaluation import checkpoint_playback

    amp = next((Path(r["run"]) for r in results if r["variant"] == "amp"), None)
    if amp is None:
        return None
    from motionprior.eval.policy_eval import EVALUATOR

    inputs = {"motion": args.motion, "references": list(references),
              "episodes": args.episodes, "seconds": args.seconds, "env_of": amp.name,
              "evaluator": EVALUATOR}
    path = args.out / PLAYBACK
    if path.exists():
        kept = json.loads(path.read_text())
        if kept.get("inputs") == inputs:
            return kept["scores"]
    try:
        values = checkpoint_playback(amp / FINAL_POLICY, args.episodes, args.seconds,
                                     references, motion_override=args.motion)
    except (MotionFileError, OSError) as e:
        print(f"note: no played-back row in the report ({e})")
        return None
    jsonio.write(path, {"inputs": inputs, "scores": values})
    return values
