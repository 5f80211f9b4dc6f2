"""Evaluation of a trainer (periodic, for best.pt) and of a checkpoint (`motionprior eval`)."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

from motionprior.env.imitation import ImitationEnv
from motionprior.eval.policy_eval import evaluate
from motionprior.motion.io import load_motion
from motionprior.sim.kinematics import with_kinematics
from motionprior.train.checkpoint import load_policy, policy_from_checkpoint
from motionprior.train.data import build_library
from motionprior.train.trainer import Trainer

EVAL_SEED = 1234
"""Default seed of `motionprior eval`; training's selection evaluations use `eval_seed` (100)."""


def evaluate_trainer(trainer: Trainer) -> dict:
    cfg = trainer.cfg
    return evaluate(trainer.env.library, trainer.env.cfg, trainer.ppo.policy.act_inference,
                    cfg.eval_episodes, cfg.eval_seconds, seed=cfg.eval_seed)


def evaluate_checkpoint(target: Path, episodes: int, seconds: float,
                        references: tuple[str, ...], out: Path | None,
                        motion_override: str | None = None, seed: int = EVAL_SEED
                        ) -> tuple[dict, Path]:
    """Evaluate a checkpoint; `motion_override` evaluates against another clip than the one
    trained on (custom-dataset runs are measured against the reference walk)."""
    cfg, state, ckpt = load_policy(target)
    if seed == cfg.eval_seed:
        raise ValueError(f"evaluation seed {seed} is the seed that selected best.pt; "
                         "choose another")
    library = build_library(motion_override or cfg.motion)
    trainer_state = state["trainer"]
    env_cfg = replace(cfg.env, tracking=cfg.reward == "tracking")
    probe = ImitationEnv(replace(env_cfg, num_envs=1), library)
    policy = policy_from_checkpoint(cfg, state, probe.num_obs, probe.num_actions, ckpt)
    # keyed by folder/stem: the IsaacGymEnvs and ProtoMotions walks share a file name
    refs = {(f"{Path(r).parent.name}/" if Path(r).parent.name else "") + Path(r).stem:
            with_kinematics(load_motion(r)) for r in references}
    result = evaluate(library, env_cfg, policy.act_inference, episodes, seconds, refs, seed)
    result = {"checkpoint": str(ckpt), "samples": int(trainer_state["samples"]),
              "iteration": int(trainer_state["iteration"]), "eval_seed": seed,
              "selection_seed": cfg.eval_seed,
              "wall_clock_s": float(state.get("elapsed") or float("nan")), **result,
              "provenance": state.get("provenance")}
    path = out or ckpt.with_name(ckpt.stem + "_eval.json")
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(result, indent=2))
    tmp.replace(path)
    return result, path
