"""What the videos and the browser viewer show, precomputed as frames of MuJoCo qpos.

A clip plays kinematically. A policy is rolled out in `ImitationEnv` worlds started from the
reference (rsi), with the reference at the same time (`env.reference_time()`: the world's
reference start plus elapsed steps) as the ghost, and each frame's pose error as the evaluator
matches it (`motion.pose_error.reference_match`, heading frame, per episode).
A world that falls is reset by the env and carries on; `resets` counts those episodes.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from motionprior.motion.errors import MotionFileError
from motionprior.motion.io import list_clips
from motionprior.motion.library import MotionLibrary
from motionprior.motion.motion import Motion, interpolate


@dataclass(frozen=True)
class Playback:
    """Frames sampled at `fps`: the character(s) and, for policies, the reference ghost."""

    name: str
    fps: float
    qpos: np.ndarray  # (F, W, nq) for W worlds
    ghost_qpos: np.ndarray | None = None  # (F, W, nq) time-synchronised reference
    pose_error: np.ndarray | None = None  # (F, W) matched pose error of each frame, metres
    """`reference_match`'s per-frame error against the clip (heading frame), per episode: its
    mean over an episode is what `motionprior eval` scores for it."""
    resets: np.ndarray | None = None  # (F, W) episodes that ended (falls) up to each frame

    @property
    def num_frames(self) -> int:
        return self.qpos.shape[0]

    @property
    def num_worlds(self) -> int:
        return self.qpos.shape[1]


def is_policy(target: str | Path) -> bool:
    """A run folder (with a checkpoint) or a `.pt` checkpoint, as opposed to motion clips."""
    p = Path(target)
    if p.is_dir():
        return any((p / n).exists() for n in ("last.pt", "best.pt", "policy.pt"))
    return p.suffix == ".pt" and p.is_file()


def load_clips(target: str | Path) -> dict[str, Motion]:
    """Clips by name from a clip (file or built-in name), a dataset manifest (every split) or
    a folder."""
    # imported here: retargeting imports mujoco, which must wait for the GL backend choice
    from motionprior.retarget.load import load_clip

    p = Path(target)
    if p.suffix.lower() in (".yaml", ".yml"):
        from motionprior.datasets.build import build_manifest

        pairs = [(m.name, m) for m in build_manifest(p).motions]
    elif p.is_dir():
        pairs = [(e.name, load_clip(e.path)[0]) for e in list_clips(p) if e.error is None]
        if not pairs:
            raise MotionFileError(p, "no readable clip in this folder")
    else:
        motion = load_clip(target)[0]  # captures (BVH) retargeted
        pairs = [(motion.name, motion)]
    out: dict[str, Motion] = {}
    for name, motion in pairs:
        key, i = name, 2
        while key in out:  # two manifest entries may share a file name
            key, i = f"{name}-{i}", i + 1
        out[key] = motion
    return out


def frame_count(seconds: float, fps: float) -> int:
    return max(1, int(round(seconds * fps)))


def motion_playback(name: str, motion: Motion, fps: float, seconds: float | None) -> Playback:
    """The clip played kinematically from its start (looping clips wrap with their offset)."""
    from motionprior.sim.kinematics import motion_qpos

    n = frame_count(motion.duration if seconds is None else seconds, fps)
    s = interpolate(motion, np.arange(n) / fps)
    return Playback(name, fps, motion_qpos(s["root_pos"], s["root_quat"], s["joint_pos"])[:, None])


@dataclass
class PolicySource:
    """A checkpoint loaded once; `playback` rolls it out on any clip of its library."""

    target: Path

    def __post_init__(self) -> None:
        from motionprior.train.checkpoint import load_policy
        from motionprior.train.data import run_library

        self.cfg, self._state, self.checkpoint = load_policy(self.target)
        self.library = run_library(self.cfg)
        self.clip_names = [m.name for m in self.library.motions]

    def playback(self, clip: int, fps: float, seconds: float, worlds: int = 1,
                 random_start: bool = False, seed: int = 0) -> Playback:
        import torch

        from motionprior.env.imitation import ImitationEnv, reference_state
        from motionprior.eval.policy_eval import prepared
        from motionprior.motion.pose_error import reference_match
        from motionprior.sim.kinematics import motion_qpos
        from motionprior.train.checkpoint import policy_from_checkpoint
        from motionprior.train.trainer import run_env_config

        lib = self.library
        # one-hot clip weights: every world tracks the chosen clip
        library = MotionLibrary(lib.motions, np.eye(lib.num_clips)[clip])
        cfg = self.cfg
        env_cfg = replace(run_env_config(cfg), num_envs=worlds, rsi_prob=1.0,
                          start_at_zero=not random_start, episode_s=seconds + 1.0)
        env = ImitationEnv(env_cfg, library, seed=seed)
        act = policy_from_checkpoint(cfg, self._state, env.num_obs, env.num_actions,
                                     self.checkpoint).act_inference

        n = frame_count(seconds, fps)
        # video frame k shows the latest policy step at or before k / fps
        step_of = np.floor(np.arange(n) / fps / env.dt + 1e-9).astype(np.int64)
        steps = int(step_of[-1])
        qpos, ghost, bodies, resets = [], [], [], []
        ended = np.zeros(worlds, dtype=np.int64)

        def record() -> None:
            sim = env.backend.state()
            ref = reference_state(library, env.ref_clip, env.reference_time())
            qpos.append(sim.qpos.copy())
            ghost.append(motion_qpos(ref["root_pos"], ref["root_quat"], ref["joint_pos"]))
            bodies.append(sim.xpos.copy())
            resets.append(ended.copy())

        with torch.no_grad():
            obs = env.reset()
            record()
            for _ in range(steps):
                obs, _, term, trunc, _ = env.step(act(obs))
                ended += (term | trunc).cpu().numpy()
                record()
        # each episode of each world matched to the clip as `eval` matches a rollout
        reference = prepared(lib.motions[clip], env.dt)
        bodies_, resets_ = np.stack(bodies), np.stack(resets)
        err = np.zeros(resets_.shape)
        for w in range(worlds):
            for episode in np.unique(resets_[:, w]):
                steps = np.flatnonzero(resets_[:, w] == episode)
                err[steps, w] = reference_match(bodies_[steps, w], reference)[0]
        name = f"{self.checkpoint.parent.name}/{self.checkpoint.name}: {self.clip_names[clip]}"
        return Playback(name, fps, np.stack(qpos)[step_of], np.stack(ghost)[step_of],
                        err[step_of], resets_[step_of])


def place_ghost(qpos: np.ndarray, ghost: np.ndarray, anchor: str,
                offset: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """Ghost qpos for display: at the reference's own place ("reference") or moved onto the
    character's ground position ("character", so a policy that walks off elsewhere still has
    its reference pose beside it), then shifted by `offset` (x, y) metres."""
    if anchor not in ("character", "reference"):
        raise ValueError(f"ghost anchor must be 'character' or 'reference', got {anchor!r}")
    out = ghost.copy()
    if anchor == "character":
        out[..., :2] = qpos[..., :2]
    out[..., :2] += np.asarray(offset, dtype=out.dtype)
    return out
