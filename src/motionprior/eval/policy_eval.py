"""Deterministic policy evaluation: pose error (time-aligned and DTW), episode length, falls."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import torch

from motionprior.characters.humanoid28 import BODY_NAMES
from motionprior.env.imitation import EnvConfig, ImitationEnv
from motionprior.motion.library import MotionLibrary
from motionprior.motion.motion import Motion, interpolate
from motionprior.motion.pose_error import dtw_pose_error, heading_frame, pose_error
from motionprior.sim.kinematics import pose_bodies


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


def local(bodies: np.ndarray) -> np.ndarray:
    """Body positions (T, 15, 3) in their pelvis's heading frame (hip axis along +y)."""
    return heading_frame(bodies, 0, BODY_NAMES.index("left_thigh"),
                         BODY_NAMES.index("right_thigh"))


def segment_dtw(sim: np.ndarray, ref: np.ndarray) -> float:
    """DTW against a reference shorter than the rollout: mean over consecutive rollout segments
    of the reference's length (a single clip cannot be warped onto several cycles)."""
    if len(sim) <= len(ref):
        return dtw_pose_error(sim, ref)
    segs = [sim[i:i + len(ref)] for i in range(0, len(sim) - len(ref) + 1, len(ref))]
    return float(np.mean([dtw_pose_error(s, ref) for s in segs]))


def score(library: MotionLibrary, bodies: list[np.ndarray], starts: np.ndarray, dt: float,
          references: dict[str, Motion] | None = None) -> dict[str, float]:
    """Pose errors of per-world body positions against each world's own reference (clip,
    start time) and against every extra reference clip, in two frames: the AMP formula's
    (root-relative, world axes) and the heading frame (keys with "local"), in which a policy
    that turned on a heading command is scored by its pose, not by the direction it faces."""
    out: dict[str, float] = {}
    pairs = []
    for b, (clip, t0) in zip(bodies, starts, strict=True):
        if len(b) >= 2:
            pairs.append((b, _reference_bodies(library.motions[int(clip)], t0, len(b), dt)))
    for tag, f in (("", lambda x: x), ("local_", local)):
        runs = [f(b) for b, _ in pairs]
        scored = [(b, f(r)) for b, (_, r) in zip(runs, pairs, strict=True)]
        out[f"{tag}pose_error_m"] = (float(np.mean([pose_error(b, r) for b, r in scored]))
                                     if scored else float("nan"))
        out[f"dtw_{tag}pose_error_m"] = (float(np.mean([dtw_pose_error(b, r)
                                                        for b, r in scored]))
                                         if scored else float("nan"))
        for name, ref in (references or {}).items():
            if ref.loop:
                vals = [dtw_pose_error(b, f(_reference_bodies(ref, 0.0, len(b), dt)))
                        for b in runs]
            else:
                vals = [segment_dtw(b, f(ref.body_pos)) for b in runs]
            out[f"dtw_{tag}pose_error_m/{name}"] = (float(np.mean(vals)) if vals
                                                     else float("nan"))
    return out


def _eval_env(library: MotionLibrary, env_cfg: EnvConfig, episodes: int, seconds: float,
              seed: int) -> ImitationEnv:
    cfg = replace(env_cfg, num_envs=episodes, rsi_prob=1.0, start_at_zero=False,
                  episode_s=seconds)
    return ImitationEnv(cfg, library, seed=seed)


def evaluate(library: MotionLibrary, env_cfg: EnvConfig, act, episodes: int = 32,
             seconds: float = 20.0, references: dict[str, Motion] | None = None,
             seed: int = 1234) -> dict:
    """Evaluate `act(obs) -> actions` on `episodes` worlds, each started from the reference
    state at a random time of a clip (seeded: the same starts every evaluation). Distinct
    starts matter: a deterministic policy from one start would give identical episodes."""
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
