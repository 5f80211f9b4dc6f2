"""Discriminator losses, gradient penalty, replay buffer and the adversarial prior."""

import copy
import math

import pytest
import torch

from motionprior.amp.discriminator import (
    Discriminator,
    DiscriminatorConfig,
    bce_loss,
    gradient_penalty,
    lsgan_loss,
    style_reward,
)
from motionprior.amp.prior import AdversarialPrior, StyleTerm
from motionprior.amp.replay import ReplayBuffer

T = torch.tensor


@pytest.mark.parametrize("activation", ["tanh", "relu"])
def test_gradient_penalty_matches_finite_differences(activation):
    torch.manual_seed(0)
    cfg = DiscriminatorConfig(hidden=(16, 8), activation=activation)
    disc = Discriminator(5, cfg).double()
    # Non-trivial normaliser stats, so the test sees that the penalty lives in normalised space.
    disc.norm.update(torch.randn(100, 5, dtype=torch.float64) * 3.0 + 2.0)
    x = torch.randn(7, 5, dtype=torch.float64) * 3.0 + 2.0

    z = disc.normalize(x)
    h = 1e-6
    grad = torch.zeros_like(z)
    with torch.no_grad():
        for i in range(z.shape[1]):
            e = torch.zeros_like(z)
            e[:, i] = h
            grad[:, i] = (disc.logits(z + e) - disc.logits(z - e)) / (2 * h)
    expected = grad.square().sum(-1).mean()

    gp = gradient_penalty(disc, x)
    assert gp.item() == pytest.approx(expected.item(), rel=1e-6)
    # The penalty must be differentiable w.r.t. the network weights to be minimised.
    (g,) = torch.autograd.grad(gp, disc.head.weight)
    assert g.abs().sum() > 0


def test_lsgan_and_bce_losses_on_hand_values():
    assert lsgan_loss(T([1.0, 1.0]), T([-1.0])).item() == 0.0
    assert lsgan_loss(T([0.0]), T([0.0])).item() == pytest.approx(1.0)
    assert lsgan_loss(T([3.0]), T([1.0])).item() == pytest.approx(4.0)
    assert bce_loss(T([0.0]), T([0.0])).item() == pytest.approx(math.log(2))
    assert bce_loss(T([30.0]), T([-30.0])).item() == pytest.approx(0.0, abs=1e-8)


def test_style_reward_on_hand_values():
    r = style_reward(T([1.0, -1.0, 0.0, 3.0, 2.0]), "lsgan")
    assert torch.allclose(r, T([1.0, 0.0, 0.75, 0.0, 0.75]))
    assert torch.allclose(style_reward(T([0.0]), "lsgan", scale=2.0), T([1.5]))
    rb = style_reward(T([0.0, -50.0, 50.0]), "bce")
    assert rb[0].item() == pytest.approx(math.log(2))
    assert rb[1].item() == pytest.approx(0.0, abs=1e-6)
    assert rb[2].item() == pytest.approx(-math.log(1e-4), rel=1e-5)  # clamped, not inf


def _rows(start, stop):
    return torch.arange(start, stop, dtype=torch.float32)[:, None].repeat(1, 2)


def test_replay_wraps_around_and_samples_filled_rows():
    buf = ReplayBuffer(dim=2, capacity=5)
    buf.insert(_rows(0, 3))
    assert len(buf) == 3
    gen = torch.Generator().manual_seed(0)
    assert set(buf.sample(200, gen)[:, 0].tolist()) == {0.0, 1.0, 2.0}
    buf.insert(_rows(3, 7))  # wraps: oldest rows 0, 1 are overwritten
    assert len(buf) == 5
    assert buf._data[:, 0].tolist() == [5.0, 6.0, 2.0, 3.0, 4.0]
    assert set(buf.sample(500, gen)[:, 0].tolist()) == {2.0, 3.0, 4.0, 5.0, 6.0}
    buf.insert(_rows(10, 17))  # more than capacity: only the newest 5 survive
    assert sorted(buf._data[:, 0].tolist()) == [12.0, 13.0, 14.0, 15.0, 16.0]
    with pytest.raises(ValueError):
        buf.insert(torch.zeros(3, 4))


def test_replay_state_round_trip():
    buf = ReplayBuffer(dim=2, capacity=5)
    buf.insert(_rows(0, 7))
    other = ReplayBuffer(dim=2, capacity=5)
    other.load_state_dict(copy.deepcopy(buf.state_dict()))
    for b in (buf, other):
        b.insert(_rows(20, 22))
    g1, g2 = torch.Generator().manual_seed(3), torch.Generator().manual_seed(3)
    assert torch.equal(buf.sample(50, g1), other.sample(50, g2))
    with pytest.raises(ValueError):
        ReplayBuffer(dim=2, capacity=6).load_state_dict(buf.state_dict())


def _linear_term(name, in_dim, weight, w, b):
    """A term whose discriminator is exactly D(x) = w . x + b (no hidden layers, no norm)."""
    cfg = DiscriminatorConfig(hidden=(), normalize_inputs=False, replay_size=100, loss="lsgan",
                              reward_scale=1.0)
    term = StyleTerm.build(name, in_dim, weight, cfg)
    with torch.no_grad():
        term.disc.head.weight.copy_(T([w]))
        term.disc.head.bias.fill_(b)
    return term


def test_two_term_reward_is_weighted_sum():
    beta = 0.3
    local = _linear_term("local", 2, beta, [1.0, 0.0], 0.0)
    glob = _linear_term("global", 3, 1 - beta, [0.0, 0.0, 1.0], -1.0)
    prior = AdversarialPrior([local, glob])
    x_l = T([[1.0, 5.0], [0.0, 5.0], [3.0, 5.0]])  # D_L = 1, 0, 3 -> r_L = 1, 0.75, 0
    x_g = T([[9.0, 9.0, 0.0], [9.0, 9.0, 2.0], [9.0, 9.0, 1.0]])  # D_H = -1, 1, 0 -> 0, 1, 0.75
    r_s, per_term = prior.reward([x_l, x_g])
    r_l, r_h = T([1.0, 0.75, 0.0]), T([0.0, 1.0, 0.75])
    assert torch.allclose(per_term["local"], r_l)
    assert torch.allclose(per_term["global"], r_h)
    assert torch.allclose(r_s, beta * r_l + (1 - beta) * r_h)
    assert not r_s.requires_grad
    with pytest.raises(ValueError, match="sum to 1"):
        AdversarialPrior([_linear_term("a", 2, 0.5, [0.0, 0.0], 0.0)])
    with pytest.raises(ValueError):
        prior.reward([x_l])


def _toy_prior(seed, batch_size=64):
    torch.manual_seed(seed)
    cfg = DiscriminatorConfig(hidden=(32, 32), lr=1e-3, batch_size=batch_size, replay_size=500)
    return AdversarialPrior([StyleTerm.build("amp", 2, 1.0, cfg)])


def _data_fn(gen):
    return lambda n: [1.0 + 0.1 * torch.randn(n, 2, generator=gen)]


def _policy(n, gen):
    return -1.0 + 0.1 * torch.randn(n, 2, generator=gen)


def test_training_separates_data_from_policy():
    prior = _toy_prior(0)
    gen = torch.Generator().manual_seed(1)
    prior.observe_policy([_policy(400, gen)])
    before = prior.update(_data_fn(gen), num_steps=1, generator=gen)
    metrics = prior.update(_data_fn(gen), num_steps=150, generator=gen)
    assert set(before) >= {
        "amp/loss",
        "amp/grad_penalty",
        "amp/d_data",
        "amp/d_policy",
        "amp/accuracy",
        "amp/reward",
    }
    assert metrics["amp/d_data"] > metrics["amp/d_policy"]
    assert metrics["amp/accuracy"] > 0.9
    assert metrics["amp/loss"] < before["amp/loss"]
    disc = prior.terms[0].disc
    with torch.no_grad():
        d_data, d_pol = disc(_data_fn(gen)(500)[0]), disc(_policy(500, gen))
    acc = 0.5 * ((d_data > 0).float().mean() + (d_pol < 0).float().mean())
    assert acc > 0.9
    r_data, _ = prior.reward([_data_fn(gen)(500)[0]])
    r_pol, _ = prior.reward([_policy(500, gen)])
    assert r_data.mean() > r_pol.mean() + 0.3


def test_update_requires_policy_samples():
    prior = _toy_prior(0)
    with pytest.raises(RuntimeError, match="observe_policy"):
        prior.update(_data_fn(torch.Generator()), 1)


def _continue(prior, seed):
    gen = torch.Generator().manual_seed(seed)
    prior.observe_policy([_policy(100, gen)])
    metrics = prior.update(_data_fn(gen), num_steps=4, generator=gen)
    return metrics, [p.detach().clone() for p in prior.terms[0].disc.parameters()]


def test_state_dict_round_trip_continues_bit_identically():
    prior = _toy_prior(0, batch_size=32)
    gen = torch.Generator().manual_seed(5)
    for _ in range(8):  # 800 samples into a 500-row replay: the pointer has wrapped
        prior.observe_policy([_policy(100, gen)])
        prior.update(_data_fn(gen), num_steps=3, generator=gen)
    state = copy.deepcopy(prior.state_dict())

    m_ref, p_ref = _continue(prior, seed=9)

    resumed = _toy_prior(123, batch_size=32)
    resumed.load_state_dict(state)
    m_res, p_res = _continue(resumed, seed=9)
    assert m_res == m_ref
    assert all(torch.equal(a, b) for a, b in zip(p_ref, p_res, strict=True))

    fresh = _toy_prior(123, batch_size=32)  # control: without the load the run differs
    fresh.observe_policy([_policy(10, gen)])
    m_fresh, _ = _continue(fresh, seed=9)
    assert m_fresh != m_ref
