"""Running a training job: run folder, logs, progress bar, periodic evaluation, checkpoints."""

from __future__ import annotations

import json
import math
import time
from dataclasses import replace
from pathlib import Path

from motionprior.env.imitation import ImitationEnv
from motionprior.eval.policy_eval import evaluate
from motionprior.motion.io import load_motion
from motionprior.motion.library import MotionLibrary, read_manifest
from motionprior.rl.trainer import (
    TrainConfig,
    Trainer,
    config_from_yaml,
    config_to_yaml,
    load_checkpoint,
    save_checkpoint,
)
from motionprior.sim.kinematics import with_kinematics


def build_library(motion: str) -> MotionLibrary:
    """A clip name/file, or a YAML manifest of clips with weights."""
    if motion.endswith((".yaml", ".yml")):
        items = read_manifest(motion)
        return MotionLibrary([with_kinematics(load_motion(f)) for f, _ in items],
                             [w for _, w in items])
    return MotionLibrary([with_kinematics(load_motion(motion))])


def _progress(enabled: bool):
    from rich.progress import (
        BarColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return Progress(TextColumn("[bold]train"), BarColumn(), TextColumn("{task.completed:,.0f}/"
                    "{task.total:,.0f} samples"), TextColumn("{task.fields[info]}"),
                    TimeElapsedColumn(), TimeRemainingColumn(), disable=not enabled)


def run_training(cfg: TrainConfig, out: Path, resume: bool, progress: bool = True) -> int:
    from torch.utils.tensorboard import SummaryWriter

    library = build_library(cfg.motion)
    trainer = Trainer(cfg, library)
    out.mkdir(parents=True, exist_ok=True)
    if resume:
        state = load_checkpoint(out / "last.pt")
        trainer.load_state_dict(state["trainer"])
        best = float(state.get("best", math.inf))
        elapsed0 = float(state.get("elapsed", 0.0))
    else:
        (out / "config.yaml").write_text(config_to_yaml(cfg))
        best, elapsed0 = math.inf, 0.0
    writer = SummaryWriter(str(out / "tb"))
    start = time.time()
    with (out / "metrics.jsonl").open("a") as log, _progress(progress) as bar:
        task = bar.add_task("train", total=cfg.max_samples, completed=trainer.samples, info="")
        while trainer.samples < cfg.max_samples:
            elapsed = elapsed0 + time.time() - start
            if cfg.max_minutes and elapsed > 60 * cfg.max_minutes:
                break
            m = trainer.iterate()
            m["wall_s"] = elapsed0 + time.time() - start
            it = trainer.iteration
            if cfg.eval_every and it % cfg.eval_every == 0:
                ev = evaluate_trainer(trainer, cfg.eval_episodes, cfg.eval_seconds)
                m.update({f"eval/{k}": v for k, v in ev.items() if isinstance(v, float)})
                # falls first, then DTW error: a policy that falls at once has a short,
                # deceptively low pose error
                score = 10.0 * ev["fall_rate"] + ev["dtw_pose_error_m"]
                if score < best:
                    best = score
                    _save(out / "best.pt", trainer, cfg, best, m["wall_s"])
            log.write(json.dumps(m) + "\n")
            log.flush()
            for k, v in m.items():
                if isinstance(v, (int, float)) and math.isfinite(v):
                    writer.add_scalar(k, v, trainer.samples)
            if it % cfg.checkpoint_every == 0:
                _save(out / "last.pt", trainer, cfg, best, m["wall_s"])
            bar.update(task, completed=trainer.samples, info=(
                f"{m['sps/total']:,.0f} sps  ep {m['episode_length']:.0f}  "
                f"r_S {m['reward/style']:.2f}"))
    _save(out / "last.pt", trainer, cfg, best, elapsed0 + time.time() - start)
    writer.close()
    print(f"run folder: {out}  samples: {trainer.samples:,}  iterations: {trainer.iteration}")
    return 0


def _save(path: Path, trainer: Trainer, cfg: TrainConfig, best: float, elapsed: float) -> None:
    save_checkpoint(path, {"format": "motionprior-checkpoint", "version": 1,
                           "config": config_to_yaml(cfg),
                           "trainer": trainer.state_dict(), "best": best, "elapsed": elapsed})


def evaluate_trainer(trainer: Trainer, episodes: int, seconds: float) -> dict:
    policy = trainer.ppo.policy
    return evaluate(trainer.env.library, trainer.env.cfg, policy.act_inference, episodes,
                    seconds)


def load_policy(path: Path):
    """(TrainConfig, policy act function, checkpoint dict) from a checkpoint or run folder."""
    if path.is_dir():
        names = ("best.pt", "last.pt", "policy.pt")
        path = next((path / n for n in names if (path / n).exists()), path / "last.pt")
    state = load_checkpoint(path)
    cfg = config_from_yaml(state["config"])
    return cfg, state, path


def policy_from_checkpoint(cfg: TrainConfig, state: dict, num_obs: int):
    """The trained actor-critic (with its observation normaliser) of a checkpoint."""
    from motionprior.rl.networks import ActorCritic

    p = cfg.ppo
    policy = ActorCritic(num_obs, 28, actor_hidden=p.actor_hidden, critic_hidden=p.critic_hidden,
                         activation=p.activation, init_std=p.init_std, learn_std=p.learn_std,
                         obs_clip=p.obs_clip)
    policy.load_state_dict(state["trainer"]["ppo"]["policy"])
    return policy.eval()


def export_policy(checkpoint: Path, out: Path) -> None:
    """A small deployable checkpoint: config and policy only (no optimiser, replay, env)."""
    state = load_checkpoint(checkpoint)
    t = state["trainer"]
    save_checkpoint(out, {"format": "motionprior-policy", "version": 1,
                          "config": state["config"], "elapsed": state.get("elapsed"),
                          "best": state.get("best"),
                          "trainer": {"ppo": {"policy": t["ppo"]["policy"]},
                                      "samples": t["samples"], "iteration": t["iteration"]}})


def evaluate_checkpoint(target: Path, episodes: int, seconds: float,
                        references: tuple[str, ...], out: Path | None,
                        motion_override: str | None = None) -> tuple[dict, Path]:
    """Evaluate a checkpoint; `motion_override` evaluates against another clip than the one
    trained on (custom-dataset runs are measured against the reference walk)."""
    cfg, state, ckpt = load_policy(target)
    library = build_library(motion_override or cfg.motion)
    trainer_state = state["trainer"]
    env_cfg = replace(cfg.env, tracking=cfg.reward == "tracking")
    num_obs = ImitationEnv(replace(env_cfg, num_envs=1), library).num_obs
    policy = policy_from_checkpoint(cfg, state, num_obs)
    # keyed by folder/stem: the IsaacGymEnvs and ProtoMotions walks share a file name
    refs = {(f"{Path(r).parent.name}/" if Path(r).parent.name else "") + Path(r).stem:
            with_kinematics(load_motion(r)) for r in references}
    result = evaluate(library, env_cfg, policy.act_inference, episodes, seconds, refs)
    result = {"checkpoint": str(ckpt), "samples": int(trainer_state["samples"]),
              "wall_clock_s": float(state.get("elapsed", float("nan"))), **result}
    path = out or ckpt.with_name(ckpt.stem + "_eval.json")
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(result, indent=2))
    tmp.replace(path)
    return result, path
