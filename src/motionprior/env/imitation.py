"""`ImitationEnv`: N humanoids stepped in parallel, reset from reference motion, observed as
AMP observes them. Torch tensors in and out; simulation behind the `Backend` boundary."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import torch

from motionprior.characters import humanoid28
from motionprior.env import features as F
from motionprior.env import rotations as R
from motionprior.env.tasks import TaskConfig, make_task
from motionprior.env.tracking import Tracking
from motionprior.motion import quat as Q
from motionprior.motion.library import MotionLibrary
from motionprior.sim.backend import Backend, make_backend
from motionprior.sim.kinematics import (
    ROOT_POS,
    ROOT_QUAT,
    motion_qpos,
    motion_qvel,
    pose_bodies,
    split_qpos,
    split_qvel,
)
from motionprior.sim.solver import SolverConfig, build_model


@dataclass(frozen=True)
class EnvConfig:
    num_envs: int = 256
    """Number of parallel worlds."""
    policy_hz: float = 30.0
    """Policy (control) rate."""
    physics_hz: float = 120.0
    """Physics rate; physics_hz / policy_hz substeps run inside one MuJoCo call."""
    nthread: int = 0
    """Simulation threads of the cpu backend (0: all usable cores)."""
    backend: Literal["cpu", "warp"] = "cpu"
    """Simulator: 'cpu' (mujoco.batch, float64) or 'warp' (MuJoCo Warp, float32, on the
    default warp device: the GPU when there is one; `pip install motionprior[gpu]`)."""
    episode_s: float = 10.0
    """Episode length before a time-out (seconds)."""
    rsi_prob: float = 1.0
    """Probability of a reference-state reset (random clip and time); else the default pose.
    1.0 (with init_std 0.1) stood the walk up in about half the samples of 0.5
    (results/efficiency)."""
    termination_height: float = 0.3
    """Root height below which an episode terminates."""
    early_termination: bool = True
    """Terminate when a body other than the feet touches the ground."""
    action_scale: float = 1.0
    """Multiplies the action-to-PD-target scale of `humanoid28.pd_offset_scale`."""
    history: int = 2
    """States kept for discriminator windows (2 = one transition s_t, s_t+1)."""
    tracking: bool = False
    """The Tracking baseline: DeepMimic's imitation reward against the time-synchronised
    reference (re-anchored to the character every cycle); the phase and the next reference
    frames join the observation."""
    track_frames: int = 2
    """Tracking: future reference frames (t+dt, t+2dt, ...) in the observation, each in the
    character's heading frame."""
    track_termination_m: float = 1.0
    """Tracking: end an episode when a hand or foot is this far (m) from the reference's
    (0: never)."""
    start_at_zero: bool = False
    """Reference resets start at the clip's beginning instead of a random time (evaluation)."""
    max_qvel: float = 1000.0
    """A world with |qvel| above this (or NaN/inf state) is counted as bad and reset."""
    solver: SolverConfig = field(default_factory=SolverConfig)
    """MuJoCo's constraint-solver settings (`motionprior bench physics` measures them)."""
    task: TaskConfig = field(default_factory=TaskConfig)
    """Task supplying r_G and its observation."""


def usable_cores() -> int:
    import os

    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()


def sim_threads(nthread: int) -> int:
    """The simulation threads an `nthread` setting asks for: 0 means every usable core."""
    return nthread or usable_cores()


class ImitationEnv:
    def __init__(self, cfg: EnvConfig, library: MotionLibrary, seed: int = 0,
                 device: str | torch.device = "cpu", backend: Backend | None = None):
        self.cfg = cfg
        self.library = library
        self.device = torch.device(device)
        self.num_envs = cfg.num_envs
        substeps = int(round(cfg.physics_hz / cfg.policy_hz))
        if abs(substeps * cfg.policy_hz - cfg.physics_hz) > 1e-6:
            raise ValueError("physics_hz must be a multiple of policy_hz")
        self.dt = 1.0 / cfg.policy_hz
        self.model = build_model(1.0 / cfg.physics_hz, cfg.solver)
        self.backend = backend or make_backend(cfg.backend, self.model, cfg.num_envs, substeps,
                                               sim_threads(cfg.nthread))
        self.generator = torch.Generator().manual_seed(seed)
        self.task = make_task(cfg.task, cfg.num_envs, self.device)
        offset, scale = humanoid28.pd_offset_scale()
        self._mid, self._half = offset, scale * cfg.action_scale
        self.max_steps = int(round(cfg.episode_s * cfg.policy_hz))
        n = cfg.num_envs
        self.steps = torch.zeros(n, dtype=torch.long)
        self.ref_clip = np.zeros(n, dtype=np.int64)
        self.ref_time0 = np.zeros(n)
        self.layout = F.LAYOUT
        self.history = torch.zeros(n, cfg.history, self.layout.dim, device=self.device)
        masses = torch.as_tensor(self.model.body_mass[1:], dtype=torch.float32,
                                 device=self.device)
        # the Tracking baseline's reference, observation, reward and terminations (None: AMP)
        self.tracking = (Tracking(cfg.track_frames, cfg.track_termination_m, library, n,
                                  self.device, masses, self.dt,
                                  lambda clips, times: reference_state(library, clips, times))
                         if cfg.tracking else None)
        self.num_obs = (F.feature_dim(F.amp_features, self.layout) + self.task.obs_dim
                        + (self.tracking.obs_dim if self.tracking else 0))
        self.num_actions = humanoid28.NUM_DOF
        self.bad_state_count = 0
        self.physics_s = 0.0  # seconds spent inside the simulator's step (profiling)
        self._default_qpos = self.model.qpos0.copy()

    # ----- state -----------------------------------------------------------------------
    def sim_state(self, ids: np.ndarray | None = None) -> F.KinState:
        """The worlds' states (`ids`: those worlds' only, in that order)."""
        s = self.backend.state()
        def t(x: np.ndarray) -> torch.Tensor:
            return torch.from_numpy((x if ids is None else x[ids]).astype(np.float32)
                                    ).to(self.device)

        root_pos, quat, joint_pos = (t(x) for x in split_qpos(s.qpos))
        lin_vel, local_ang_vel, joint_vel = (t(x) for x in split_qvel(s.qvel))
        return F.KinState(root_pos, quat, lin_vel, R.quat_rotate(quat, local_ang_vel),
                          joint_pos, joint_vel, t(s.xpos)[:, list(F.KEY_BODY_IDS)])

    def reference_time(self) -> np.ndarray:
        return self.ref_time0 + self.steps.numpy() * self.dt

    def _observation(self, state: F.KinState, ids: np.ndarray | None = None) -> torch.Tensor:
        """Every world's observation, or (`ids`, with `state` those worlds' states) theirs."""
        sel = slice(None) if ids is None else ids
        parts = [F.amp_features(state), self.task.observation(state.root_quat, ids)]
        if self.tracking:
            parts.append(self.tracking.observation(state, self.ref_clip[sel],
                                                   self.reference_time()[sel], ids))
        return torch.cat(parts, dim=-1)

    # ----- resets ------------------------------------------------------------------------
    def reset(self) -> torch.Tensor:
        self._reset_worlds(np.arange(self.num_envs))
        return self._observation(self.sim_state())

    def _reset_worlds(self, ids: np.ndarray) -> None:
        if len(ids) == 0:
            return
        g = self.generator
        lib = self.library
        clips = lib.sample_clips(len(ids), g)
        times = lib.sample_times(clips, g)
        if self.cfg.start_at_zero:
            times = np.zeros_like(times)
        self.ref_clip[ids], self.ref_time0[ids] = clips, times
        if self.tracking:
            self.tracking.reset(ids, clips, times)
        rsi = torch.rand(len(ids), generator=g).numpy() < self.cfg.rsi_prob
        # tracking needs the reference's body positions too (its centre of mass)
        s = reference_state(lib, clips, times) if self.tracking else lib.state(clips, times)
        qpos = np.tile(self._default_qpos, (len(ids), 1))
        qvel = np.zeros((len(ids), self.model.nv))
        # default-pose worlds start at the reference's ground position, facing its heading
        qpos[:, ROOT_POS][:, :2] = s["root_pos"][:, :2]
        qpos[:, ROOT_QUAT] = Q.quat_from_axis_angle(np.array([0.0, 0.0, 1.0]),
                                              Q.heading_angle(s["root_quat"]))
        qpos[rsi] = motion_qpos(s["root_pos"], s["root_quat"], s["joint_pos"])[rsi]
        qvel[rsi] = motion_qvel(s["root_quat"], s["root_lin_vel"], s["root_ang_vel"],
                                s["joint_vel"])[rsi]
        self.backend.set_state(ids, qpos, qvel)
        tid = torch.as_tensor(ids)
        self.steps[tid] = 0
        state = self.sim_state(ids)
        self.task.reset(tid.to(self.device), state.root_quat, g)
        now = self.layout.pack(state)
        hist = now[:, None, :].repeat(1, self.cfg.history, 1)
        if rsi.any() and self.cfg.history > 1:
            # reference worlds get the reference's past as their history window
            k = self.cfg.history
            past = (times[rsi, None] - self.dt * np.arange(k - 1, 0, -1)[None, :]).reshape(-1)
            ref = F.KinState.from_motion_state(
                reference_state(lib, np.repeat(clips[rsi], k - 1), past), self.device)
            hist[torch.as_tensor(rsi), :-1] = self.layout.pack(ref).reshape(
                -1, k - 1, self.layout.dim)
        self.history[tid] = hist
        if self.tracking:
            self.tracking.started(ids, self.backend.state().xpos[ids], s["body_pos"])

    def state_dict(self) -> dict[str, object]:
        task = {k: v.clone() for k, v in vars(self.task).items() if isinstance(v, torch.Tensor)}
        return {"rows": {k: torch.from_numpy(v) for k, v in self.backend.get_rows().items()},
                "steps": self.steps.clone(), "ref_clip": torch.from_numpy(self.ref_clip.copy()),
                "ref_time0": torch.from_numpy(self.ref_time0.copy()),
                "history": self.history.clone(), "task": task,
                **({"tracker": self.tracking.state_dict()} if self.tracking else {}),
                "generator": self.generator.get_state(), "bad_states": self.bad_state_count}

    def load_state_dict(self, state: dict) -> None:
        self.backend.set_rows({k: v.numpy() for k, v in state["rows"].items()})
        self.steps = state["steps"].clone()
        self.ref_clip = state["ref_clip"].numpy().copy()
        self.ref_time0 = state["ref_time0"].numpy().copy()
        self.history = state["history"].clone().to(self.device)
        if self.tracking and "tracker" in state:  # none before re-anchoring: identity anchors
            self.tracking.load_state_dict(state["tracker"])
        for k, v in state["task"].items():
            setattr(self.task, k, v.clone().to(self.device))
        self.generator.set_state(state["generator"])
        self.bad_state_count = int(state["bad_states"])

    # ----- stepping ----------------------------------------------------------------------
    def targets(self, actions: torch.Tensor) -> np.ndarray:
        a = torch.clamp(actions, -1.0, 1.0).detach().cpu().double().numpy()
        return self._mid + a * self._half

    def step(self, actions: torch.Tensor):
        """Returns (obs, task_reward, terminated, truncated, info). `info` holds the
        pre-reset observation (`final_obs`), the discriminator window ending at the new state
        (`window`, (N, history, layout.dim)), `valid` (False for worlds with a bad state), the
        tracking reward and the reference's differences (`tracking_delta`) where enabled, and
        `bad_states` (count this step)."""
        targets = self.targets(actions)
        tic = time.perf_counter()
        self.backend.step(targets)
        self.physics_s += time.perf_counter() - tic
        self.task.step(self.generator)
        self.steps += 1
        raw = self.backend.state()
        bad_np = ~(np.isfinite(raw.qpos).all(1) & np.isfinite(raw.qvel).all(1)) | (
            np.abs(raw.qvel).max(1) > self.cfg.max_qvel) | raw.diverged
        if bad_np.any():
            # a blown-up world must never reach the learner: put it in the default pose, with
            # its body positions recomputed (writing qpos alone would leave NaN in xpos)
            ids = np.nonzero(bad_np)[0]
            self.backend.set_state(ids, np.tile(self._default_qpos, (len(ids), 1)),
                                   np.zeros((len(ids), self.model.nv)))
        state = self.sim_state()
        bad = torch.as_tensor(bad_np, device=self.device)
        vec = self.layout.pack(state)
        self.history = torch.cat([self.history[:, 1:], vec[:, None, :]], dim=1)
        window = self.history.clone()
        reward = self.task.reward(state.root_lin_vel)
        info: dict[str, object] = {"window": window, "valid": ~bad,
                                   "body_pos": raw.xpos.copy()}
        if self.task.has_reward:  # for evaluation; the same targets as the reward's
            info["task_errors"] = self.task.errors(state.root_lin_vel)
        height = state.root_pos[:, 2]
        fell = height < self.cfg.termination_height
        if self.cfg.early_termination:
            contact = torch.as_tensor(raw.ground_contact.max(1) > 0, device=self.device)
            fell = fell | contact
        if self.tracking:
            info["tracking_reward"], off, info["tracking_delta"] = self.tracking.step(
                state, raw.xpos, self.ref_clip, self.reference_time())
            fell = fell | off
        obs = self._observation(state)  # after re-anchoring: next frames as the reward sees them
        terminated = fell | bad
        truncated = (self.steps >= self.max_steps).to(self.device) & ~terminated
        if self.tracking:  # a tracked non-looping clip ends with its reference
            ended = self.tracking.ended(self.ref_clip, self.reference_time())
            truncated = truncated | (ended & ~terminated)
        reward = torch.where(bad, torch.zeros_like(reward), reward)
        info["final_obs"] = obs
        self.bad_state_count += int(bad_np.sum())
        info["bad_states"] = int(bad_np.sum())
        done = (terminated | truncated).cpu().numpy()
        if done.any():
            obs = self.end_episodes(np.nonzero(done)[0], obs)
        return obs, reward, terminated, truncated, info

    def end_episodes(self, ids: np.ndarray, obs: torch.Tensor) -> torch.Tensor:
        """End the episodes of worlds `ids` now (the step's own terminations and time-outs,
        or a reason the env does not see: the trainer's style termination): reset them, and
        return `obs` with their rows the new episodes' first observations."""
        self._reset_worlds(ids)
        obs = obs.clone()
        obs[torch.as_tensor(ids, device=obs.device)] = self._observation(self.sim_state(ids), ids)
        return obs


def reference_state(library: MotionLibrary, clips: np.ndarray, times: np.ndarray
                    ) -> dict[str, np.ndarray]:
    """`library.state` with body positions by forward kinematics of the interpolated pose: the
    one way a reference pose is made, wherever it is compared with or fed to the simulation.

    Blending the frames' body positions instead would give no pose of the character between
    frames (hands and feet cut their arcs: up to 3.5 mm on the walk); simulated states are FK
    of their pose, so reference states must be too, or the discriminator could tell demo from
    policy by that alone."""
    s = library.state(clips, times)
    s["body_pos"] = pose_bodies(s)
    return s
