"""Task/style mixing rules: direction, bounds, smoothing, refusal and resume."""

import copy
import random

import pytest
import torch

from motionprior.amp.weighting import (
    AdaptiveStep,
    AdaptiveWeighting,
    FixedWeighting,
    RatioStep,
    RatioWeighting,
    WeightingConfig,
    make_weighting,
)


def test_adaptive_moves_toward_the_worse_objective():
    up = AdaptiveWeighting(1.0, 1.0)
    up.update(mean_r_task=0.9, mean_r_style=0.2)  # L_G = 0.1 < L_S = 0.8
    assert up.alpha == pytest.approx(0.5 + 0.05 * 0.7 / 0.9)
    down = AdaptiveWeighting(1.0, 1.0)
    down.update(mean_r_task=0.2, mean_r_style=0.9)
    assert down.alpha == pytest.approx(0.5 - 0.05 * 0.7 / 0.9)
    same = AdaptiveWeighting(1.0, 1.0)
    same.update(0.6, 0.6)
    assert same.alpha == pytest.approx(0.5)


@pytest.mark.parametrize("make", [AdaptiveWeighting, RatioWeighting])
def test_alpha_stays_within_bounds(make):
    w = make(1.0, 1.0, alpha_min=0.2, alpha_max=0.7)
    for _ in range(300):
        w.update(1.0, 0.0)  # style as bad as possible
        assert 0.2 <= w.alpha <= 0.7
    assert w.alpha == 0.7
    for _ in range(300):
        w.update(0.0, 1.0)
        assert 0.2 <= w.alpha <= 0.7
    assert w.alpha == 0.2
    rng = random.Random(0)
    for _ in range(300):
        w.update(rng.random(), rng.random())
        assert 0.2 <= w.alpha <= 0.7


def test_adaptive_ema_on_hand_numbers():
    w = AdaptiveWeighting(1.0, 1.0, eta=0.1, ema=0.9)
    w.update(0.8, 0.4)  # first update initialises the EMA: L_G = 0.2, L_S = 0.6
    assert w.metrics()["L_G"] == pytest.approx(0.2)
    assert w.metrics()["L_S"] == pytest.approx(0.6)
    assert w.alpha == pytest.approx(0.5 + 0.1 * 0.4 / 0.8)  # 0.55
    w.update(0.4, 0.9)  # raw L_G = 0.6, L_S = 0.1
    l_g, l_s = 0.9 * 0.2 + 0.1 * 0.6, 0.9 * 0.6 + 0.1 * 0.1  # 0.24, 0.55
    assert w.metrics()["L_G"] == pytest.approx(l_g)
    assert w.metrics()["L_S"] == pytest.approx(l_s)
    # Smoothed L_S still exceeds L_G, so alpha keeps rising although this iteration reversed.
    assert w.alpha == pytest.approx(0.55 + 0.1 * (l_s - l_g) / (l_s + l_g))
    assert w.alpha == pytest.approx(0.5892405, abs=1e-6)


def test_ratio_rule_values():
    w = RatioWeighting(1.0, 1.0, ema=0.5)
    w.update(0.8, 0.4)  # L_G = 0.2, L_S = 0.6 -> target 0.75
    assert w.alpha == pytest.approx(0.5 * 0.5 + 0.5 * 0.75)
    w.update(0.4, 0.9)  # L_G = 0.4, L_S = 0.35 -> target 0.35 / 0.75
    assert w.alpha == pytest.approx(0.5 * 0.625 + 0.5 * 0.35 / 0.75)
    instant = RatioWeighting(1.0, 1.0, ema=0.0, alpha_max=0.9)
    instant.update(0.7, 0.1)  # target 0.9 / 1.2 = 0.75
    assert instant.alpha == pytest.approx(0.75)
    instant.update(1.0, 0.0)  # target 1.0, clipped
    assert instant.alpha == 0.9


def test_combine_uses_current_alpha():
    r_g, r_s = torch.tensor([1.0, 0.0, 0.5]), torch.tensor([0.0, 1.0, 0.5])
    w = AdaptiveWeighting(2.0, 4.0, eta=0.1)
    assert torch.allclose(w.combine(r_g, r_s), 0.5 * 2.0 * r_g + 0.5 * 4.0 * r_s)
    w.update(0.9, 0.1)
    a = w.alpha
    assert a > 0.5
    assert torch.allclose(w.combine(r_g, r_s), (1 - a) * 2.0 * r_g + a * 4.0 * r_s)


def test_fixed_rule_is_unchanged_by_updates():
    w = FixedWeighting(0.5, 0.5)
    r_g, r_s = torch.tensor([1.0, 0.2]), torch.tensor([0.4, 0.8])
    before = w.combine(r_g, r_s)
    assert torch.allclose(before, 0.5 * r_g + 0.5 * r_s)
    for _ in range(10):
        w.update(0.9, 0.1)
    assert torch.equal(w.combine(r_g, r_s), before)
    assert w.alpha == 0.5
    assert w.metrics()["L_G"] == pytest.approx(0.1)  # raw last values, for logging
    assert FixedWeighting(1.0, 3.0).alpha == 0.75
    assert torch.allclose(FixedWeighting(0.3, 2.0).combine(None, r_s), 2.0 * r_s)


def test_make_weighting_builds_each_rule_and_refuses_without_task():
    cfg = WeightingConfig(rule="adaptive", w_task=1.0, w_style=1.0, eta=0.2, alpha_min=0.3)
    w = make_weighting(cfg, has_task=True)
    assert isinstance(w.step, AdaptiveStep) and w.step.eta == 0.2
    w.update(1.0, 0.0)
    assert w.alpha == pytest.approx(0.7)  # L_S - L_G = 1: the full step eta toward style
    w.update(0.0, 1.0)
    # EMA (0.9): L_G = 0.1, L_S = 0.9, so alpha moves on by 0.2 * 0.8 / 1.0
    assert w.alpha == pytest.approx(0.86)
    assert isinstance(make_weighting(WeightingConfig(rule="ratio"), True).step, RatioStep)
    assert isinstance(make_weighting(WeightingConfig(), True), FixedWeighting)
    for rule in ("adaptive", "ratio"):
        with pytest.raises(ValueError, match="needs a task reward.*--task heading"):
            make_weighting(WeightingConfig(rule=rule), has_task=False)
    style_only = make_weighting(WeightingConfig(rule="fixed"), has_task=False)
    assert style_only.alpha == 1.0
    with pytest.raises(ValueError):
        AdaptiveWeighting(1.0, 1.0, alpha0=0.95)  # outside [alpha_min, alpha_max]


@pytest.mark.parametrize("make", [AdaptiveWeighting, RatioWeighting])
def test_state_round_trip_resumes_alpha_sequence(make):
    rng = random.Random(1)
    rewards = [(rng.random(), rng.random()) for _ in range(20)]
    w = make(1.0, 1.0)
    for r in rewards[:10]:
        w.update(*r)
    state = copy.deepcopy(w.state_dict())
    ref = []
    for r in rewards[10:]:
        w.update(*r)
        ref.append(w.alpha)

    resumed = make(1.0, 1.0)
    resumed.load_state_dict(state)
    seq = []
    for r in rewards[10:]:
        resumed.update(*r)
        seq.append(resumed.alpha)
    assert seq == ref

    fresh = make(1.0, 1.0)  # control: the EMA state matters
    fresh_seq = []
    for r in rewards[10:]:
        fresh.update(*r)
        fresh_seq.append(fresh.alpha)
    assert fresh_seq != ref
