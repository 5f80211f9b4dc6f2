"""Evaluation of a trainer (periodic, for best.pt) and of a checkpoint (`motionprior eval`)."""

from __future__ import annotations

import math
from pathlib import Path

from motionprior import jsonio
from motionprior.datasets.build import build_manifest
from motionprior.eval.policy_eval import evaluate, playback_score
from motionprior.motion.io import reference_name
from motionprior.retarget.load import load_clip
from motionprior.sim.kinematics import with_kinematics
from motionprior.train.checkpoint import load_policy, policy_from_checkpoint
from motionprior.train.config import TrainConfig
from motionprior.train.data import build_library, is_manifest, run_library
from motionprior.train.trainer import Trainer, run_env_config

EVAL_SEED = 1234
"""Default seed of `motionprior eval`; training's selection evaluations use `eval_seed` (100)."""


def evaluate_trainer(trainer: Trainer, trained: bool = False) -> dict:
    """The periodic evaluation of the deployed policy (`trained`: of the trained weights,
    which differ from it when the run averages them)."""
    cfg = trainer.cfg
    policy = trainer.ppo.policy if trained else trainer.deployed_policy
    return evaluate(trainer.env.library, trainer.env.cfg, policy.act_inference,
                    cfg.eval_episodes, cfg.eval_seconds, seed=cfg.eval_seed)


def _loaded(cfg: TrainConfig, motion_override: str | None, references: tuple[str, ...]):
    """A checkpoint config's evaluation library, env config and references."""
    library = build_library(motion_override) if motion_override else run_library(cfg)
    env_cfg = run_env_config(cfg)
    # any clip the trainer could use: captures (BVH, AMASS) are retargeted as for training;
    # each clip of a dataset manifest is a reference of its own, MANIFEST/CLIP
    refs = {}
    for r in references:
        if is_manifest(r):
            refs.update({f"{reference_name(r)}/{m.name}": with_kinematics(m)
                         for m in build_manifest(r).motions})
        else:
            refs[reference_name(r)] = with_kinematics(load_clip(r)[0])
    return library, env_cfg, refs


def walking_speed(library, references: dict) -> float:
    """The walking command's speed: the primary (first) reference's mean root speed, else
    the training library's first clip's; the same for every run evaluated against them."""
    first = next(iter(references.values()), None) or library.motions[0]
    return first.mean_root_speed


def evaluate_checkpoint(target: Path, episodes: int, seconds: float,
                        references: tuple[str, ...], out: Path | None,
                        motion_override: str | None = None, seed: int = EVAL_SEED,
                        turning: bool = True) -> tuple[dict, Path]:
    """Evaluate a checkpoint (a task policy under its own commands and under the walking
    command; `turning` False: walking only); `motion_override` evaluates against another clip
    than the one trained on (custom-dataset runs are measured against the reference walk)."""
    cfg, state, ckpt = load_policy(target)
    if seed == cfg.eval_seed:  # refused before the clips are loaded (retargeting takes time)
        raise ValueError(f"evaluation seed {seed} is the seed that selected best.pt; "
                         "choose another")
    library, env_cfg, refs = _loaded(cfg, motion_override, references)
    trainer_state = state["trainer"]
    policy = policy_from_checkpoint(cfg, state, path=ckpt)
    result = evaluate(library, env_cfg, policy.act_inference, episodes, seconds, refs, seed,
                      walking_speed=walking_speed(library, refs), turning=turning)
    result = {"checkpoint": str(ckpt), "samples": int(trainer_state["samples"]),
              "iteration": int(trainer_state["iteration"]), "eval_seed": seed,
              "selection_seed": cfg.eval_seed,
              "wall_clock_s": float(state.get("elapsed") or float("nan")), **result,
              "provenance": state.get("provenance")}
    path = out or ckpt.with_name(ckpt.stem + "_eval.json")
    jsonio.write(path, result)
    return result, path


def checkpoint_playback(target: Path, episodes: int, seconds: float, references: tuple[str, ...],
                     motion_override: str | None = None, seed: int = EVAL_SEED) -> dict:
    """`evaluate_checkpoint`'s pose errors for a perfect imitator of the evaluation clips
    (played back from the same starts under the checkpoint's env config)."""
    library, env_cfg, refs = _loaded(load_policy(target)[0], motion_override, references)
    return playback_score(library, env_cfg, episodes, seconds, refs, seed)


ROWS = (("dtw_local_pose_error_m", "DTW pose error vs the training clip, heading frame (m)"),
        ("dtw_pose_error_m", "DTW pose error vs the training clip, world axes (m)"),
        ("local_pose_error_m", "time-aligned pose error, heading frame (m)"),
        ("pose_error_m", "time-aligned pose error, world axes (m)"),
        ("fall_rate", "fall rate"), ("episode_length_s", "mean episode length (s)"),
        ("task_reward", "task reward"))


def eval_markdown(result: dict) -> str:
    """The evaluation as a markdown table with what it measured: the README's results table is
    this text, regenerated by `motionprior eval ... --markdown`. DTW is `reference_match`'s
    phase-robust match; a task policy's rows under the walking command come second."""
    prov = (result.get("provenance") or {}).get("segments") or []
    made = (f"{len(prov)} training segment(s), commit {str(prov[0].get('commit'))[:7]}"
            if prov else "no provenance recorded")
    wall = result.get("wall_clock_s")
    lines = [f"`{result['checkpoint']}`: {result['samples']:,} samples, "
             + (f"{wall / 60:.0f} min of training, " if wall and math.isfinite(wall) else "")
             + f"{made}. {result['episodes']} episodes of at most {result['seconds_cap']:g} s "
             f"from seeded random reference times (evaluation seed {result['eval_seed']}; "
             f"best.pt was selected on seed {result['selection_seed']}; evaluator "
             f"{result.get('evaluator', 1)}).", "", "| metric | value |", "| --- | --- |"]
    parts = [("", result)] + ([(f"walking at {result['walking']['speed_mps']:.3g} m/s: ",
                                result["walking"])] if "walking" in result else [])
    for lead, part in parts:
        for key, name in ROWS:
            if key in part:
                lines.append(f"| {lead}{name} | {part[key]:.4f} |")
        for key, v in part.items():
            for prefix, frame in (("dtw_local_pose_error_m/", ", heading frame"),
                                  ("dtw_pose_error_m/", ", world axes")):
                if key.startswith(prefix):
                    lines.append(f"| {lead}DTW pose error vs {key[len(prefix):]}{frame} (m) "
                                 f"| {v:.4f} |")
    return "\n".join(lines) + "\n"
