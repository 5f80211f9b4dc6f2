"""Task/style rules on synthetic reward streams: relative losses, direction, bounds,
equilibrium, scale invariance, resume; the normalised-advantage channels."""

import copy
import math
import random

import pytest
import torch

from motionprior.amp.weighting import (
    AdaptiveWeighting,
    FixedWeighting,
    NormalizedAdvantageWeighting,
    RelativeLosses,
    WeightingConfig,
    make_weighting,
)


def _run(w, stream):
    out = []
    for r_g, r_s in stream:
        w.update(r_g, r_s)
        out.append(w.alpha)
    return out


def test_relative_losses_on_hand_numbers():
    rl = RelativeLosses(ema=0.5, baseline_ema=0.75)
    rl.update(0.8, 2.0)  # first update sets both EMAs: L = 1
    assert rl.loss("G") == 1.0 and rl.loss("S") == 1.0
    rl.update(0.4, 2.0)
    # recent 0.5*0.8 + 0.5*0.4 = 0.6; baseline 0.75*0.8 + 0.25*0.4 = 0.7
    assert rl.loss("G") == pytest.approx(0.7 / 0.6)
    assert rl.loss("S") == pytest.approx(1.0)
    with pytest.raises(ValueError, match="slower"):
        RelativeLosses(ema=0.99, baseline_ema=0.9)


def test_adaptive_step_on_hand_numbers():
    l_s = 1.75 / 1.5  # style falls: L_S = (0.75*2 + 0.25*1) / (0.5*2 + 0.5*1)
    target = 0.5 * l_s / (0.5 * l_s + 0.5 * 1.0)  # 0.5385
    for eta, alpha in ((0.1, target), (0.02, 0.52)):  # free step; step limited to eta
        w = AdaptiveWeighting(1.0, 1.0, RelativeLosses(0.5, 0.75), eta=eta)
        w.update(0.8, 2.0)
        assert w.alpha == 0.5
        w.update(0.8, 1.0)
        assert w.target() == pytest.approx(target)
        assert w.alpha == pytest.approx(alpha)


def test_equal_relative_losses_hold_alpha0_whatever_the_scales():
    """Scales 10x apart, a plateau, and co-moving streams: L_G = L_S, so alpha stays at a0."""
    rng = random.Random(0)
    base = [0.3 + 0.5 * rng.random() for _ in range(300)]
    for a0 in (0.5, 0.3):
        w = AdaptiveWeighting(1.0, 1.0, alpha0=a0)
        alphas = _run(w, [(b, 10.0 * b) for b in base])  # style = 10 x task, same shape
        assert max(abs(a - a0) for a in alphas) < 1e-9
        w = AdaptiveWeighting(1.0, 1.0, alpha0=a0)
        alphas = _run(w, [(0.7, 13.0)] * 200)  # plateaus at unrelated levels
        assert alphas[-1] == a0 and w.metrics()["L_G"] == w.metrics()["L_S"] == 1.0


def test_sudden_change_moves_alpha_toward_the_falling_objective_then_back():
    w = AdaptiveWeighting(1.0, 1.0)
    _run(w, [(0.8, 5.0)] * 300)  # steady state at a0
    assert w.alpha == pytest.approx(0.5)
    after = _run(w, [(0.4, 5.0)] * 30)  # the task gets harder: its reward halves
    assert w.metrics()["L_G"] > 1.0 and w.metrics()["L_S"] == pytest.approx(1.0)
    assert min(after) < 0.4  # more weight (1 - alpha) on the task
    assert all(b <= a + 1e-12 for a, b in zip(after[:5], after[1:6], strict=True))
    later = _run(w, [(0.4, 5.0)] * 1500)  # the baseline catches up: back to the equilibrium
    assert later[-1] == pytest.approx(0.5, abs=0.01)

    w = AdaptiveWeighting(1.0, 1.0)
    _run(w, [(0.8, 5.0)] * 300)
    after = _run(w, [(0.8, 1.0)] * 30)  # style reward collapses (a discriminator that wins)
    assert max(after) > 0.6
    w = AdaptiveWeighting(1.0, 1.0)
    _run(w, [(0.8, 1.0)] * 300)
    after = _run(w, [(0.8, 5.0)] * 30)  # style reward jumps (a frozen, exploited discriminator)
    assert min(after) < 0.4


def test_alpha_stays_in_bounds_and_moves_at_most_eta():
    w = AdaptiveWeighting(1.0, 1.0, alpha_min=0.2, alpha_max=0.7, eta=0.03)
    rng = random.Random(1)
    stream = ([(0.9, 10.0)] * 50 + [(0.9, 1e-9)] * 200 + [(1e-9, 10.0)] * 300
              + [(rng.random() * 2, rng.random() * 20) for _ in range(300)])
    prev = w.alpha
    for r in stream:
        w.update(*r)
        assert 0.2 <= w.alpha <= 0.7
        assert abs(w.alpha - prev) <= 0.03 + 1e-12
        assert all(math.isfinite(v) for v in w.metrics().values())
        prev = w.alpha
    alphas = _run(AdaptiveWeighting(1.0, 1.0, alpha_min=0.2, alpha_max=0.7),
                  [(0.9, 10.0)] * 50 + [(0.9, 1e-9)] * 100)
    assert max(alphas) == 0.7  # the style collapse drives alpha to its bound, not beyond


def test_combine_uses_current_alpha():
    r_g, r_s = torch.tensor([1.0, 0.0, 0.5]), torch.tensor([0.0, 1.0, 0.5])
    w = AdaptiveWeighting(2.0, 4.0)
    assert torch.allclose(w.combine(r_g, r_s), 0.5 * 2.0 * r_g + 0.5 * 4.0 * r_s)
    _run(w, [(0.9, 2.0)] * 10 + [(0.9, 0.5)] * 5)
    a = w.alpha
    assert a > 0.5
    assert torch.allclose(w.combine(r_g, r_s), (1 - a) * 2.0 * r_g + a * 4.0 * r_s)


def test_fixed_rule_is_unchanged_by_updates():
    w = FixedWeighting(0.5, 0.5)
    r_g, r_s = torch.tensor([1.0, 0.2]), torch.tensor([0.4, 0.8])
    before = w.combine(r_g, r_s)
    assert torch.allclose(before, 0.5 * r_g + 0.5 * r_s)
    _run(w, [(0.9, 0.1), (0.3, 0.8)] * 5)
    assert torch.equal(w.combine(r_g, r_s), before)
    assert w.alpha == 0.5 and w.metrics()["L_G"] != 1.0  # losses logged, not used
    assert FixedWeighting(1.0, 3.0).alpha == 0.75
    assert torch.allclose(FixedWeighting(0.3, 2.0).combine(None, r_s), 2.0 * r_s)
    assert w.channel_weights == (1.0,)


def test_normadv_keeps_two_channels_with_fixed_weights():
    w = NormalizedAdvantageWeighting(0.3, 0.7)
    r_g, r_s = torch.rand(4, 3), torch.rand(4, 3) * 10
    both = w.combine(r_g, r_s)
    assert both.shape == (4, 3, 2)
    assert torch.equal(both[..., 0], r_g) and torch.equal(both[..., 1], r_s)
    assert w.channel_weights == (0.3, 0.7)
    _run(w, [(0.9, 0.1)] * 5)
    assert w.channel_weights == (0.3, 0.7) and w.alpha == pytest.approx(0.7)
    with pytest.raises(ValueError, match="positive"):
        NormalizedAdvantageWeighting(0.0, 1.0)


def test_make_weighting_builds_each_rule_and_refuses_without_task():
    cfg = WeightingConfig(rule="adaptive", w_task=1.0, w_style=1.0, eta=0.2, alpha_min=0.3,
                          ema=0.5, baseline_ema=0.8)
    w = make_weighting(cfg, has_task=True)
    assert isinstance(w, AdaptiveWeighting) and w.eta == 0.2 and w.alpha_min == 0.3
    assert (w.losses.ema, w.losses.baseline_ema) == (0.5, 0.8)
    assert isinstance(make_weighting(WeightingConfig(rule="normadv"), True),
                      NormalizedAdvantageWeighting)
    assert isinstance(make_weighting(WeightingConfig(), True), FixedWeighting)
    for rule in ("adaptive", "normadv"):
        with pytest.raises(ValueError, match="needs a task reward.*--task heading"):
            make_weighting(WeightingConfig(rule=rule), has_task=False)
    style_only = make_weighting(WeightingConfig(rule="fixed"), has_task=False)
    assert style_only.alpha == 1.0
    with pytest.raises(ValueError):
        AdaptiveWeighting(1.0, 1.0, alpha0=0.95)  # outside [alpha_min, alpha_max]


@pytest.mark.parametrize("make", [lambda: AdaptiveWeighting(1.0, 1.0),
                                  lambda: FixedWeighting(1.0, 1.0),
                                  lambda: NormalizedAdvantageWeighting(1.0, 1.0)])
def test_state_round_trip_resumes_the_sequence(make):
    rng = random.Random(1)
    stream = [(rng.random(), 5 * rng.random()) for _ in range(60)]
    w = make()
    _run(w, stream[:30])
    state = copy.deepcopy(w.state_dict())
    ref = [(a, w.metrics()) for a in _run(w, stream[30:])]
    resumed = make()
    resumed.load_state_dict(state)
    seq = [(a, resumed.metrics()) for a in _run(resumed, stream[30:])]
    assert [a for a, _ in seq] == [a for a, _ in ref]
    assert resumed.metrics() == w.metrics()
    fresh = make()  # control: the stored state matters
    _run(fresh, stream[30:])
    assert fresh.metrics() != w.metrics()


def test_superseded_adaptive_state_is_refused():
    w = AdaptiveWeighting(1.0, 1.0)
    with pytest.raises(ValueError, match="superseded"):
        w.load_state_dict({"alpha": 0.9, "L_G": 0.1, "L_S": 0.5})
