"""Deterministic policy evaluation: pose error (time-aligned, and the phase-robust DTW of
`motion.pose_error.reference_match`), episode length, falls; for task policies also under a
constant walking command."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import torch

from motionprior.env.imitation import EnvConfig, ImitationEnv
from motionprior.env.tasks import walking_command
from motionprior.motion.library import MotionLibrary
from motionprior.motion.motion import Motion, interpolate
from motionprior.motion.pose_error import (
    Reference,
    local,
    pose_error,
    prepare_reference,
    reference_error,
)
from motionprior.sim.kinematics import pose_bodies, with_kinematics

EVALUATOR = 2
"""Version of the evaluator, recorded in every evaluation: 1 was e5b0c69's endpoint-pinned
DTW at the references' native rates; 2 is `reference_match` and the walking evaluation."""


def rollout_bodies(env: ImitationEnv, act, seconds: float
                   ) -> tuple[list[np.ndarray], np.ndarray, np.ndarray, float, np.ndarray]:
    """Run every world once (its first episode, capped); returns per-world body positions
    (T_i, bodies, 3), whether each fell, each world's reference (clip, start time), the mean
    task reward over the episodes' steps and the mean task errors (heading: speed, direction;
    empty without a task)."""
    n = env.num_envs
    cap = int(round(seconds / env.dt))
    obs = env.reset()
    clip0, time0 = env.ref_clip.copy(), env.ref_time0.copy()
    frames: np.ndarray | None = None
    length = np.full(n, cap)
    fell = np.zeros(n, dtype=bool)
    alive = np.ones(n, dtype=bool)
    reward_sum, reward_count = 0.0, 0
    error_sum = np.zeros(0)
    with torch.no_grad():
        for t in range(cap):
            obs, task_r, term, trunc, info = env.step(act(obs))
            reward_sum += float(task_r.cpu().numpy()[alive].sum())
            reward_count += int(alive.sum())
            if "task_errors" in info:
                errs = info["task_errors"].cpu().numpy()[alive].sum(0)
                error_sum = errs if error_sum.size == 0 else error_sum + errs
            if frames is None:
                frames = np.zeros((cap, *info["body_pos"].shape))
            frames[t] = info["body_pos"]
            ended = (term | trunc).cpu().numpy() & alive
            fell |= term.cpu().numpy() & alive
            length[ended] = t + 1
            alive &= ~ended
            if not alive.any():
                break
    bodies = [frames[:length[i], i] for i in range(n)]
    return (bodies, fell, np.stack([clip0, time0], 1), reward_sum / max(reward_count, 1),
            error_sum / max(reward_count, 1))


def _reference_bodies(ref: Motion, t0: float, steps: int, dt: float) -> np.ndarray:
    return pose_bodies(interpolate(ref, t0 + dt * np.arange(1, steps + 1)))


def prepared(motion: Motion, dt: float) -> Reference:
    """A clip as a `Reference` for rollouts at policy step `dt`."""
    m = motion if motion.body_pos is not None else with_kinematics(motion)
    return prepare_reference(m.body_pos, m.fps, m.loop, 1.0 / dt, m.name)


def score(library: MotionLibrary, bodies: list[np.ndarray], starts: np.ndarray, dt: float,
          references: dict[str, Motion] | None = None) -> dict[str, float]:
    """Pose errors of per-world body positions: time-aligned against each world's own
    reference (clip, start time), and by `reference_error` against each world's clip and
    every extra reference. In two frames: the AMP formula's (root-relative, world axes: the
    AMP paper's Table 3 against the training clip) and the heading frame (keys with "local"),
    in which a policy that turned on a heading command is scored by its pose, not by the
    direction it faces; extra references in the heading frame only."""
    own = [prepared(m, dt) for m in library.motions]
    extra = {name: prepared(m, dt) for name, m in (references or {}).items()}
    worlds = [(b, int(clip), t0) for b, (clip, t0) in zip(bodies, starts, strict=True)
              if len(b) >= 2]
    same_time = [_reference_bodies(library.motions[c], t0, len(b), dt) for b, c, t0 in worlds]
    out: dict[str, float] = {}
    for tag, heading in (("", False), ("local_", True)):
        frame = local if heading else (lambda x: x)
        values = {
            f"{tag}pose_error_m": [pose_error(frame(b), frame(r))
                                   for (b, _, _), r in zip(worlds, same_time, strict=True)],
            f"dtw_{tag}pose_error_m": [reference_error(b, own[c], heading) for b, c, _ in worlds],
            # other references in the heading frame only: world axes would score the facing
            **{f"dtw_{tag}pose_error_m/{name}": [reference_error(b, ref, heading)
                                                 for b, _, _ in worlds]
               for name, ref in extra.items() if heading}}
        out.update({k: float(np.mean(v)) if v else float("nan") for k, v in values.items()})
    return out


def _eval_env(library: MotionLibrary, env_cfg: EnvConfig, episodes: int, seconds: float,
              seed: int) -> ImitationEnv:
    cfg = replace(env_cfg, num_envs=episodes, rsi_prob=1.0, start_at_zero=False,
                  episode_s=seconds)
    return ImitationEnv(cfg, library, seed=seed)


def evaluate(library: MotionLibrary, env_cfg: EnvConfig, act, episodes: int = 32,
             seconds: float = 20.0, references: dict[str, Motion] | None = None,
             seed: int = 1234, walking_speed: float | None = None,
             turning: bool = True) -> dict:
    """Evaluate `act(obs) -> actions` on `episodes` worlds, each started from the reference
    state at a random time of a clip (seeded: the same starts every evaluation). Distinct
    starts matter: a deterministic policy from one start would give identical episodes.
    `walking_speed`: a task policy is evaluated a second time from the same starts under the
    constant `walking_command` at this speed, as `result["walking"]`; `turning` False skips
    its evaluation under the task's own (turning) commands."""
    task = walking_speed is not None and env_cfg.task.name != "none"
    out = _evaluate(library, env_cfg, act, episodes, seconds, references, seed) \
        if turning or not task else {}
    if task:
        walking = replace(env_cfg, task=walking_command(env_cfg.task, walking_speed))
        out["walking"] = {"speed_mps": walking_speed,
                          **_evaluate(library, walking, act, episodes, seconds, references,
                                      seed)}
    return {"evaluator": EVALUATOR, **out}


def walking_view(result: dict) -> dict:
    """An evaluation's numbers under the walking command: its "walking" part for a task
    policy, the evaluation itself for a pure-style one (it walks as it likes)."""
    return result.get("walking", result)


def _evaluate(library: MotionLibrary, env_cfg: EnvConfig, act, episodes: int, seconds: float,
              references: dict[str, Motion] | None, seed: int) -> dict:
    env = _eval_env(library, env_cfg, episodes, seconds, seed)
    bodies, fell, starts, task_reward, task_errors = rollout_bodies(env, act, seconds)
    out: dict = {"episodes": episodes, "seconds_cap": seconds,
                 "episode_length_s": float(np.mean([len(b) for b in bodies]) * env.dt),
                 "fall_rate": float(fell.mean()),
                 **score(library, bodies, starts, env.dt, references)}
    if env.task.has_reward:
        out["task_reward"] = task_reward
        out["heading_speed_error_mps"], out["heading_direction_error_rad"] = (
            float(e) for e in task_errors)
    return out


def playback_score(library: MotionLibrary, env_cfg: EnvConfig, episodes: int = 32,
                   seconds: float = 20.0, references: dict[str, Motion] | None = None,
                   seed: int = 1234) -> dict[str, float]:
    """What `evaluate` would score for a perfect imitator: the clips played back kinematically
    (no physics) from the same starts, for the whole cap. Against the training clip it is 0;
    against another reference it is how far exact imitation of the training clip is from it
    (a policy can score lower there only by moving unlike its training clip)."""
    env = _eval_env(library, env_cfg, episodes, seconds, seed)
    env.reset()
    starts = np.stack([env.ref_clip, env.ref_time0], 1)
    steps = int(round(seconds / env.dt))
    bodies = [_reference_bodies(library.motions[int(c)], t0, steps, env.dt) for c, t0 in starts]
    return score(library, bodies, starts, env.dt, references)
