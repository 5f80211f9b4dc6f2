"""The glue between env, features, prior and PPO: the state layout, style-input slicing,
feature invariances, demo windows of non-looping clips, and the trainer's reward assembly."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from motionprior.amp.demo import data_windows
from motionprior.amp.inputs import hierarchical, plain_amp
from motionprior.env import features as F
from motionprior.env import rotations as R
from motionprior.env.imitation import EnvConfig
from motionprior.env.tasks import TaskConfig
from motionprior.motion.io import load_motion
from motionprior.motion.library import MotionLibrary
from motionprior.sim.kinematics import with_kinematics
from motionprior.train.config import TrainConfig
from motionprior.train.data import build_library
from motionprior.train.trainer import Trainer


def random_states(n: int, seed: int = 0) -> F.KinState:
    g = torch.Generator().manual_seed(seed)
    q = torch.randn(n, 4, generator=g)
    return F.KinState(
        root_pos=torch.randn(n, 3, generator=g) + torch.tensor([0.0, 0.0, 1.0]),
        root_quat=q / q.norm(dim=-1, keepdim=True),
        root_lin_vel=torch.randn(n, 3, generator=g),
        root_ang_vel=torch.randn(n, 3, generator=g),
        joint_pos=torch.randn(n, F.LAYOUT.num_dof, generator=g),
        joint_vel=torch.randn(n, F.LAYOUT.num_dof, generator=g),
        key_pos=torch.randn(n, F.LAYOUT.num_key, 3, generator=g))


# --------------------------------------------------------------------------- layout
def test_layout_packs_fields_in_order_and_round_trips():
    lay = F.LAYOUT
    assert lay.dim == 3 + 4 + 3 + 3 + 28 + 28 + 3 * 4
    s = random_states(5)
    v = lay.pack(s)
    sl = lay.slices()
    assert torch.equal(v[:, sl["joint_vel"]], s.joint_vel)
    assert torch.equal(v[:, sl["key_pos"]], s.key_pos.reshape(5, -1))
    back = lay.unpack(v.reshape(5, 1, -1))
    for name in lay.sizes:
        assert torch.equal(getattr(back, name), getattr(s, name)), name
    # a character with another hinge count changes the layout in one place
    other = F.StateLayout(num_dof=10, num_key=2)
    assert other.dim == 13 + 20 + 6 and other.slices()["key_pos"] == slice(33, 39)


# --------------------------------------------------------------------------- style inputs
@pytest.mark.parametrize("inp", plain_amp() + hierarchical(window=4), ids=lambda i: i.name)
def test_style_inputs_take_the_last_states_in_order(inp):
    b, h = 3, 6
    states = random_states(b * h, seed=1)  # every state in every window distinct
    windows = F.LAYOUT.pack(states).reshape(b, h, -1)
    got = inp(windows)
    feats = inp.features(states).reshape(b, h, -1)
    expect = feats[:, h - inp.window:].reshape(b, -1)
    assert got.shape == (b, inp.dim())
    assert torch.equal(got, expect)
    # the order matters: reversed windows give other inputs
    assert not torch.allclose(inp(windows.flip(1)), got)


# --------------------------------------------------------------------------- invariance
def test_features_are_invariant_to_yaw_and_xy_translation():
    s = random_states(16, seed=2)
    yaw = R.yaw_quat(torch.full((16,), 1.1))
    shift = torch.tensor([3.0, -2.0, 0.0])
    k = s.key_pos.shape[1]
    yk = yaw[:, None, :].expand(-1, k, -1)
    moved = F.KinState(
        root_pos=R.quat_rotate(yaw, s.root_pos) + shift,
        root_quat=R.quat_mul(yaw, s.root_quat),
        root_lin_vel=R.quat_rotate(yaw, s.root_lin_vel),
        root_ang_vel=R.quat_rotate(yaw, s.root_ang_vel),
        joint_pos=s.joint_pos, joint_vel=s.joint_vel,
        key_pos=R.quat_rotate(yk, s.key_pos) + shift)
    for f in (F.amp_features, F.local_features, F.global_features):
        torch.testing.assert_close(f(moved), f(s), atol=1e-5, rtol=0)
    # a pitch is no symmetry: features see it (the test could fail)
    tilted = replace(s, root_quat=R.quat_mul(
        torch.tensor([[0.9238795, 0.3826834, 0.0, 0.0]]).expand(16, -1), s.root_quat))
    assert (F.global_features(tilted) - F.global_features(s)).abs().max() > 0.1


# --------------------------------------------------------------------------- demo windows
class ExtremeTimesLibrary(MotionLibrary):
    """sample_times at the extremes 0 and duration - end_margin, alternately."""

    def sample_times(self, clips, generator=None, end_margin=0.0):
        u = np.resize([0.0, 1.0], len(clips))
        return u * np.maximum(self.durations[clips] - end_margin, 0.0)


def test_non_looping_windows_stay_inside_the_clip():
    clip = with_kinematics(load_motion("walk").with_frames(loop=False))
    h, dt = 10, 1.0 / 30.0
    lib = ExtremeTimesLibrary([clip])
    win = data_windows(lib, 8, h, dt, torch.Generator().manual_seed(0))
    root = win[..., F.LAYOUT.slices()["root_pos"]]
    steps = (root[:, 1:] - root[:, :-1]).norm(dim=-1)
    # no window is frozen at either end of the clip (where the library clamps time)
    assert steps.min() > 1e-3
    # and the latest windows end at the clip's last frame, the earliest start at its first
    last = torch.as_tensor(clip.root_pos[-1], dtype=torch.float32)
    first = torch.as_tensor(clip.root_pos[0], dtype=torch.float32)
    assert (root[1, -1] - last).abs().max() < 1e-5
    assert (root[0, 0] - first).abs().max() < 1e-5
    # on the real library, random windows are never frozen either
    real = data_windows(MotionLibrary([clip]), 500, h, dt, torch.Generator().manual_seed(1))
    r = real[..., F.LAYOUT.slices()["root_pos"]]
    assert (r[:, 1:] - r[:, :-1]).norm(dim=-1).min() > 1e-3


# --------------------------------------------------------------------------- rewards
def test_trainer_reward_assembly(monkeypatch):
    cfg = TrainConfig(num_steps=6, seed=4, env=EnvConfig(num_envs=5, nthread=1,
                                                         task=TaskConfig(name="heading")))
    cfg = replace(cfg, disc=replace(cfg.disc, batch_size=16, replay_size=1000),
                  ppo=replace(cfg.ppo, actor_hidden=(16,), critic_hidden=(16,)))
    trainer = Trainer(cfg, build_library("walk"))
    env_step, seen = trainer.env.step, {}

    def step(actions):  # world 1 is flagged invalid (a bad state) on every step
        out = env_step(actions)
        out[4]["valid"] = out[4]["valid"].clone()
        out[4]["valid"][1] = False
        return out

    monkeypatch.setattr(trainer.env, "step", step)
    set_rewards = trainer.ppo.storage.set_rewards
    monkeypatch.setattr(trainer.ppo.storage, "set_rewards",
                        lambda r: (seen.setdefault("rewards", r.clone()), set_rewards(r)))
    update = trainer.weighting.update
    monkeypatch.setattr(trainer.weighting, "update",
                        lambda t, s: (seen.setdefault("means", (t, s)), update(t, s)))
    insert = trainer.prior.terms[0].replay.insert
    monkeypatch.setattr(trainer.prior.terms[0].replay, "insert",
                        lambda x: (seen.setdefault("replay", x.clone()), insert(x)))
    trainer.iterate()

    task = trainer._task_r
    w = trainer.weighting
    style = (seen["rewards"] - w.w_task * task) / w.w_style
    assert torch.all(style[:, 1] == 0)  # invalid world: zero style reward
    assert torch.all(style[:, [0, 2, 3, 4]] > 0)
    mean_task, mean_style = seen["means"]
    assert mean_task == pytest.approx(float(task.mean()))
    assert mean_style == pytest.approx(float(style.mean()), abs=1e-6)
    # the replay buffer got the valid windows only, featurised by the style input
    valid = torch.ones(6, 5, dtype=torch.bool)
    valid[:, 1] = False
    expect = trainer._inputs[0][valid]  # each step's features of its window
    assert seen["replay"].shape == (6 * 4, trainer.inputs[0].dim())
    assert torch.equal(seen["replay"], expect)


def test_strict_json_writes_null_for_non_finite_numbers(tmp_path) -> None:
    import json
    import math

    import numpy as np

    from motionprior import jsonio

    data = {"a": float("nan"), "b": [1.0, float("inf"), np.float32(2.5)], "c": (np.nan, 3)}
    text = jsonio.dumps(data)
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads(text) == {"a": None, "b": [1.0, None, 2.5], "c": [None, 3]}
    jsonio.write(tmp_path / "x.json", {"v": -math.inf})
    assert json.loads((tmp_path / "x.json").read_text()) == {"v": None}
