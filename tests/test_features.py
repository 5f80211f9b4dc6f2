"""Simulated and reference states give the same features: a clip played kinematically in the
simulator is observed exactly as the motion library describes it, across the loop wrap, in
single states, in windows, and in the env's history at episode starts."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from motionprior.amp.demo import data_windows
from motionprior.amp.inputs import hierarchical, plain_amp
from motionprior.env import features as F
from motionprior.env.imitation import (
    EnvConfig,
    ImitationEnv,
    reference_state,
)
from motionprior.motion.io import load_motion
from motionprior.motion.library import MotionLibrary
from motionprior.sim.kinematics import motion_qpos, motion_qvel, with_kinematics

TOL = 1e-5
FEATURES = {"amp": F.amp_features, "local": F.local_features, "global": F.global_features}


class FixedTimesLibrary(MotionLibrary):
    """A library whose sampled times are given (cycled), to place windows on the loop wrap."""

    def __init__(self, motions, times: np.ndarray):
        super().__init__(motions)
        self.fixed_times = np.asarray(times, dtype=np.float64)

    def sample_times(self, clips, generator=None, end_margin=0.0):
        return np.resize(self.fixed_times, len(clips))


@pytest.fixture(scope="module")
def walk():
    return with_kinematics(load_motion("walk"))


@pytest.fixture(scope="module")
def library(walk) -> MotionLibrary:
    return MotionLibrary([walk])


def _wrap_times(duration: float, rng: np.random.Generator, n: int) -> np.ndarray:
    """Random times over three cycles, plus times right at and around each wrap."""
    eps = np.array([-1e-3, -1e-9, 0.0, 1e-9, 1e-3])
    edges = np.concatenate([k * duration + eps for k in (1, 2)])
    return np.concatenate([rng.uniform(0.0, 3.0 * duration, n), edges, [0.0]])


def _play(env: ImitationEnv, s: dict[str, np.ndarray]) -> F.KinState:
    """Set every world to one reference state through the simulator and read it back."""
    n = s["root_pos"].shape[0]
    qpos = motion_qpos(s["root_pos"], s["root_quat"], s["joint_pos"])
    qvel = motion_qvel(s["root_quat"], s["root_lin_vel"], s["root_ang_vel"], s["joint_vel"])
    env.backend.set_state(np.arange(n), qpos, qvel)
    return env.sim_state()


def _env(library: MotionLibrary, n: int, **kw) -> ImitationEnv:
    return ImitationEnv(EnvConfig(num_envs=n, nthread=1, **kw), library, seed=3)


def hold_actions(env: ImitationEnv) -> torch.Tensor:
    """Actions whose PD targets are the default pose (zero hinge angles)."""
    zero, one = env.targets(torch.zeros(1, 28))[0], env.targets(torch.ones(1, 28))[0]
    a = torch.as_tensor(-zero / (one - zero), dtype=torch.float32)
    return a.expand(env.num_envs, -1).clone()


def _max_diff(a: F.KinState, b: F.KinState) -> dict[str, float]:
    return {k: float((f(a) - f(b)).abs().max()) for k, f in FEATURES.items()}


def test_feature_dims(library):
    s = F.KinState.from_motion_state(reference_state(library, np.zeros(3, int), np.zeros(3)))
    assert {k: f(s).shape for k, f in FEATURES.items()} == {
        "amp": (3, 81), "local": (3, 68), "global": (3, 25)}
    assert [i.dim() for i in plain_amp()] == [2 * 81]
    assert [i.dim() for i in hierarchical(window=10)] == [2 * 68, 10 * 25]


def test_played_clip_has_the_reference_features(library, walk):
    times = _wrap_times(walk.duration, np.random.default_rng(0), 120)
    clips = np.zeros(len(times), dtype=np.int64)
    ref = reference_state(library, clips, times)
    env = _env(library, len(times))
    diff = _max_diff(_play(env, ref), F.KinState.from_motion_state(ref))
    assert max(diff.values()) <= TOL, diff
    # the times reach past the first cycle, where the root has moved on by the cycle offset
    beyond = times > 2 * walk.duration
    assert beyond.sum() > 10
    assert ref["root_pos"][beyond, 0].min() > walk.root_pos[:, 0].max()


def test_reference_bodies_are_fk_of_the_blended_pose_only(library, walk):
    # The library blends poses, never body positions: the one reference path is FK of the
    # blended pose. At frame times it is the clip's own FK (the wrap, t = k * duration, and
    # its cycle offset included), and the simulator agrees with it.
    n = walk.num_frames - 1  # a loop's last frame is the next cycle's frame 0
    frames = np.concatenate([np.arange(n) / walk.fps, walk.duration + np.arange(n) / walk.fps])
    clips = np.zeros(len(frames), dtype=np.int64)
    assert "body_pos" not in library.state(clips, frames)
    s = reference_state(library, clips, frames)
    np.testing.assert_allclose(s["body_pos"][:n], walk.body_pos[:n], atol=1e-6)
    np.testing.assert_allclose(s["body_pos"][n:], walk.body_pos[:n] + walk.cycle_offset,
                               atol=1e-6)
    env = _env(library, len(frames))
    diff = _max_diff(_play(env, s), F.KinState.from_motion_state(s))
    assert max(diff.values()) <= TOL, diff
    # Between frames a linear blend of body positions would be no pose of the character
    mid = (np.arange(walk.num_frames - 1) + 0.5) / walk.fps
    fk = reference_state(library, np.zeros(len(mid), dtype=np.int64), mid)["body_pos"]
    blended = 0.5 * (walk.body_pos[:-1] + walk.body_pos[1:])
    assert np.abs(blended - fk).max() > 1e-4


def _sim_windows(env: ImitationEnv, library, end_times: np.ndarray, h: int, dt: float):
    """(n, h, F.LAYOUT.dim) windows of simulator-played reference states ending at end_times."""
    past = end_times[:, None] - dt * np.arange(h - 1, -1, -1)[None, :]
    ref = reference_state(library, np.zeros(past.size, dtype=np.int64), past.reshape(-1))
    sim = F.LAYOUT.pack(_play(env, ref)).reshape(len(end_times), h, F.LAYOUT.dim)
    return sim, F.LAYOUT.pack(F.KinState.from_motion_state(ref)).reshape(sim.shape)


def test_windows_across_the_wrap_match(library, walk):
    h, dt = 10, 1.0 / 30.0
    d = walk.duration
    # windows ending just after a wrap (their early states lie before it), right at it,
    # beyond one cycle, and starting before t = 0 (negative times wrap backwards)
    ends = np.array([d + 0.5 * dt, d + 3 * dt, d, 2 * d + 0.1, 2 * d - 1e-4, 4 * dt, 0.0,
                     0.37, 1.9 * d])
    env = _env(library, len(ends) * h)
    sim, ref = _sim_windows(env, library, ends, h, dt)
    assert sim.shape == (len(ends), h, F.LAYOUT.dim)
    for inp in plain_amp() + hierarchical(window=h):
        a, b = inp(sim), inp(ref)
        assert a.shape == (len(ends), inp.dim())
        assert (a - b).abs().max() <= TOL, inp.name


def test_data_windows_are_reference_states_back_in_time(walk):
    h, dt = 10, 1.0 / 30.0
    d = walk.duration
    ends = np.array([0.05, d - 0.01, 0.5 * d, 0.0])  # first two cross the wrap backwards
    lib = FixedTimesLibrary([walk], ends)
    win = data_windows(lib, len(ends), h, dt, torch.Generator().manual_seed(0))
    assert win.shape == (len(ends), h, F.LAYOUT.dim) and win.dtype == torch.float32
    env = _env(lib, len(ends) * h)
    sim, ref = _sim_windows(env, lib, ends, h, dt)
    assert (win - ref).abs().max() <= TOL
    assert (win - sim).abs().max() <= TOL  # demo windows are poses the simulator can hold
    for inp in hierarchical(window=h):
        assert inp(win).shape == (len(ends), inp.dim())


def test_env_history_at_reference_resets_is_the_reference_past(walk):
    h = 10
    d = walk.duration
    lib = FixedTimesLibrary([walk], [0.1, 0.5 * d, d - 0.02, 0.0])  # 0.1 and 0: past < 0
    env = ImitationEnv(EnvConfig(num_envs=8, nthread=1, rsi_prob=1.0, history=h), lib)
    env.reset()
    now = F.LAYOUT.pack(env.sim_state())
    assert (env.history[:, -1] - now).abs().max() == 0
    past = env.ref_time0[:, None] - env.dt * np.arange(h - 1, -1, -1)[None, :]
    ref = reference_state(lib, np.repeat(env.ref_clip, h), past.reshape(-1))
    expect = F.LAYOUT.pack(F.KinState.from_motion_state(ref)).reshape(8, h, F.LAYOUT.dim)
    assert (env.history - expect).abs().max() <= TOL
    # the first step's window continues it: the oldest state drops out
    _, _, term, trunc, info = env.step(hold_actions(env))
    keep = ~(term | trunc)
    assert keep.any()
    assert (info["window"][keep, :-1] - expect[keep, 1:]).abs().max() <= TOL


def test_env_history_at_default_resets_repeats_the_current_state(library):
    env = ImitationEnv(EnvConfig(num_envs=6, nthread=1, rsi_prob=0.0, history=10), library)
    env.reset()
    now = F.LAYOUT.pack(env.sim_state())
    assert torch.equal(env.history, now[:, None, :].expand(-1, 10, -1))
