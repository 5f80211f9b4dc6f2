"""ADD: differences from the synchronised reference, their normaliser, the zero-vector
discriminator, its per-group weights, and a training run on the walk."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from motionprior.amp.differential import group_sensitivity, zero_data
from motionprior.amp.discriminator import DiscriminatorConfig
from motionprior.amp.prior import AdversarialPrior, StyleTerm
from motionprior.env import features as F
from motionprior.env.imitation import EnvConfig, ImitationEnv, reference_state
from motionprior.motion.io import load_motion
from motionprior.motion.library import MotionLibrary
from motionprior.nn.normalizer import MeanAbsNorm
from motionprior.sim.kinematics import motion_qpos, motion_qvel, with_kinematics
from motionprior.train.presets import preset_config
from motionprior.train.trainer import Trainer

DIM = F.feature_dim(F.differential_features)


@pytest.fixture(scope="module")
def library() -> MotionLibrary:
    return MotionLibrary([with_kinematics(load_motion("walk"))])


def test_groups_cover_the_features_and_each_field_moves_only_its_group(library) -> None:
    groups = F.differential_groups()
    assert sum(s.stop - s.start for s in groups.values()) == DIM == 3 + 6 + 28 + 12 + 6 + 28
    times = np.linspace(0.0, library.durations[0], 8)
    ref = F.KinState.from_motion_state(reference_state(library, np.zeros(8, np.int64), times))
    for field, group in (("joint_pos", "joint angles"), ("joint_vel", "joint rates"),
                         ("root_lin_vel", "root velocities"), ("key_pos", "key bodies")):
        sim = F.KinState(**{**vars(ref), field: getattr(ref, field) + 0.1})
        delta = F.differential_features(ref) - F.differential_features(sim)
        moved = [g for g, sl in groups.items() if delta[:, sl].abs().max() > 1e-6]
        assert moved == [group], field
    # a rigid shift on the ground moves the root position only
    off = torch.tensor([0.3, -0.2, 0.0])
    sim = F.KinState(**{**vars(ref), "root_pos": ref.root_pos + off,
                        "key_pos": ref.key_pos + off})
    delta = F.differential_features(ref) - F.differential_features(sim)
    assert [g for g, sl in groups.items() if delta[:, sl].abs().max() > 1e-6] == [
        "root position"]


def test_delta_is_zero_on_the_reference_and_the_env_reports_it(library) -> None:
    n = 16
    env = ImitationEnv(EnvConfig(num_envs=n, nthread=1, tracking=True, rsi_prob=1.0), library)
    env.reset()
    clips, now = env.ref_clip, env.reference_time()
    ref, ref_bodies = env.tracking._raw(clips, now)
    _, _, delta = env.tracking.step(ref, ref_bodies.numpy(), clips, now)
    assert torch.equal(delta, torch.zeros(n, DIM))
    # the simulator put exactly on the reference: zero up to float32 round trips
    s = reference_state(library, clips, now)
    env.backend.set_state(np.arange(n), motion_qpos(s["root_pos"], s["root_quat"],
                                                    s["joint_pos"]),
                          motion_qvel(s["root_quat"], s["root_lin_vel"], s["root_ang_vel"],
                                      s["joint_vel"]))
    _, _, delta = env.tracking.step(env.sim_state(), env.backend.state().xpos, clips, now)
    assert delta.abs().max() < 1e-4
    _, _, _, _, info = env.step(torch.zeros(n, 28))
    assert info["tracking_delta"].shape == (n, DIM)
    assert info["tracking_delta"].abs().max() > 1e-3  # zero actions leave the reference


def test_mean_abs_norm_keeps_each_dimensions_mean_abs_at_one() -> None:
    g = torch.Generator().manual_seed(0)
    scales = torch.logspace(-2, 2, 6)
    norm = MeanAbsNorm(6)
    x = torch.randn(10, 6, generator=g)
    assert torch.equal(norm(x), x)  # identity before any update
    for _ in range(20):
        norm.update(torch.randn(500, 6, generator=g) * scales)
    fresh = norm(torch.randn(20_000, 6, generator=g) * scales)
    torch.testing.assert_close(fresh.abs().mean(0), torch.ones(6), atol=0.03, rtol=0)
    assert torch.equal(norm(torch.zeros(3, 6)), torch.zeros(3, 6))  # zero stays zero
    assert norm.count.item() == 10_000


def _trained_term(dim: int, steps: int, seed: int = 0) -> StyleTerm:
    torch.manual_seed(seed)
    cfg = DiscriminatorConfig(hidden=(64, 32), batch_size=256, grad_penalty=1.0, lr=1e-3)
    term = StyleTerm.build("add", dim, 1.0, cfg, differential=True)
    prior = AdversarialPrior([term])
    g = torch.Generator().manual_seed(seed)
    prior.observe_policy([torch.randn(4096, dim, generator=g)])
    prior.update(lambda n: [zero_data(n, dim)], steps, g)
    return term


def test_the_discriminator_ranks_a_smaller_difference_above_a_larger_one() -> None:
    dim = 12
    term = _trained_term(dim, steps=60)
    d = torch.randn(2000, dim, generator=torch.Generator().manual_seed(1))
    rewards = [term.reward(s * d).mean().item() for s in (0.0, 0.25, 1.0, 2.0)]
    assert rewards == sorted(rewards, reverse=True) and rewards[0] - rewards[-1] > 0.5
    # most single samples too: a difference scaled down earns more than itself
    assert (term.reward(0.25 * d) > term.reward(d)).float().mean() > 0.9


def test_group_sensitivity_of_a_linear_discriminator_is_its_mean_abs_weight() -> None:
    term = StyleTerm.build("add", 5, 1.0, DiscriminatorConfig(hidden=()), differential=True)
    with torch.no_grad():
        term.disc.head.weight.copy_(torch.tensor([[1.0, -3.0, 0.5, 0.0, -2.0]]))
    term.observe(torch.randn(100, 5) * 7.0)  # the gradient is w.r.t. the normalised input
    got = group_sensitivity(term, torch.randn(50, 5), {"a": slice(0, 2), "b": slice(2, 5)})
    assert got == pytest.approx({"a": 2.0, "b": 2.5 / 3})


def test_walk_add_trains_and_rewards_from_its_differential_term(library) -> None:
    from dataclasses import replace

    cfg = preset_config("walk-add")
    assert (cfg.reward, cfg.env.rsi_prob, cfg.ppo.gamma) == ("add", 1.0, 0.95)
    cfg = replace(cfg, num_steps=8, env=replace(cfg.env, num_envs=8, nthread=1),
                  disc=replace(cfg.disc, batch_size=32, replay_size=256),
                  ppo=replace(cfg.ppo, actor_hidden=(32,), critic_hidden=(32,)))
    trainer = Trainer(cfg, library)
    assert trainer.env.tracking is not None and [t.name for t in trainer.prior.terms] == ["add"]
    for _ in range(2):
        m = trainer.iterate()
    assert m["samples"] == 128 and 0.0 < m["reward/style_add"] == m["reward/style"]
    term = trainer.prior.terms[0]
    assert term.disc.norm.count.item() == 128  # the fresh rollouts, each sample once
    assert len(term.replay) == 128
    assert set(m) >= {f"add/weight/{g}" for g in F.differential_groups()}
