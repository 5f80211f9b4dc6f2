"""The noise budget (`eval.noise`): hand-computed decomposition and textbook power values."""

from __future__ import annotations

import math

import pytest

from motionprior.eval import noise

KEY = "walking/dtw_local_pose_error_m"
K = "dtw_local_pose_error_m"


def _entry(variant: str, value: float, seed2: float | None = None,
           tail: list[float] | None = None) -> dict:
    e = {"variant": variant, KEY: value}
    if seed2 is not None:
        e["seed2"] = {K: seed2}
    if tail is not None:
        e["tail"] = [{K: v} for v in tail]
    return e


def test_textbook_power() -> None:
    # Cohen: 64 per group detect d = 0.5 with 80 % power at two-sided 0.05 (t-test)
    assert noise.seeds_for(0.5, 1.0, comparisons=1) == 64
    assert noise.power(0.5, 1.0, 64, 1) == pytest.approx(0.80, abs=0.005)
    d = noise.min_difference(1.0, 64, 1)
    assert d == pytest.approx(0.4991, abs=0.002) and noise.power(d, 1.0, 64, 1) == \
        pytest.approx(0.8, abs=1e-6)
    # Bonferroni over 5 arms needs a larger difference at the same seeds
    assert noise.min_difference(1.0, 64, 5) > 1.2 * d
    assert math.isnan(noise.min_difference(1.0, 1, 1))


def test_paired_power_and_what_the_scores_resolve() -> None:
    # one-sample t-test on paired differences: 34 pairs detect 0.5 sd with 80 % power
    assert noise.power(0.5, 1.0, 34, 1, paired=True) >= 0.8
    assert noise.power(0.5, 1.0, 33, 1, paired=True) < 0.8
    scores = {"amp": {0: 1.0, 1: 2.0, 2: 3.0}, "adaptive": {0: 1.4, 1: 2.6, 2: 3.5},
              "hierarchical": {0: 1.0, 1: 2.1, 2: 2.9, 7: 5.0}}  # seed 7: no amp pair
    a = noise.achieved(scores, ["adaptive", "hierarchical"], comparisons=2)
    # pooled within-arm variance: amp 1.0, adaptive 1.11 (2 df each), hierarchical
    # (sum of squares about 2.75 over 3 df)
    hier = sum((x - 2.75) ** 2 for x in (1.0, 2.1, 2.9, 5.0))
    assert a["v_scores"] == pytest.approx((2 * 1.0 + 2 * 1.11 + hier) / 7, abs=1e-9)
    assert a["df_scores"] == 7
    # differences from amp: adaptive 0.4, 0.6, 0.5 and hierarchical 0, 0.1, -0.1 (0.01 each)
    assert a["v_diff"] == pytest.approx(0.01) and a["df_diff"] == 4
    assert a["seeds"] == 3 and a["pairs"] == 3  # medians of (3, 4) rounded down, of (3, 3)
    assert noise.power(a["unpaired_m"], a["v_scores"], 3, 2) == pytest.approx(0.8, abs=1e-6)
    assert noise.power(a["paired_m"], a["v_diff"], 3, 2, paired=True) == pytest.approx(
        0.8, abs=1e-6)


def test_budget_separates_the_three_parts() -> None:
    entries = [_entry("amp", 0.060, seed2=0.062), _entry("amp", 0.070, seed2=0.068),
               _entry("amp", 0.080), _entry("hierarchical", 0.050), _entry("hierarchical", 0.054)]
    borrowed = [_entry("noise", 0.06, tail=[0.055, 0.060, 0.065])]
    b = noise.budget(entries, KEY, borrowed)
    # evaluation seed: ((0.002)^2 / 2 + (0.002)^2 / 2) / 2 = 2e-6
    assert b["v_eval"] == pytest.approx(2e-6) and b["df_eval"] == 2
    # checkpoints: var(0.055, 0.06, 0.065) = 2.5e-5 observed, less 2e-6
    assert b["v_checkpoint_observed"] == pytest.approx(2.5e-5) and b["df_checkpoint"] == 2
    assert b["v_checkpoint"] == pytest.approx(2.3e-5)
    # within arms: (2e-4 + 8e-6) / (2 + 1) pooled = 6.933e-5; seed part = that - 2.5e-5
    assert b["v_within"] == pytest.approx(2.08e-4 / 3) and b["df_within"] == 3
    assert b["v_seed"] == pytest.approx(2.08e-4 / 3 - 2.5e-5) and not b["seed_clamped"]
    assert b["checkpoints_per_run"] == 1  # these runs are scored by their final policy
    assert noise.run_variance(b, 1) == b["v_within"]
    assert noise.run_variance(b, 5) == pytest.approx(b["v_seed"] + 2.5e-5 / 5)
    # the tracking baseline's own spread stays out of the AMP arms' budget
    more = [*entries, _entry("tracking", 0.01, seed2=0.03), _entry("tracking", 0.09)]
    assert noise.budget(more, KEY, borrowed) == b


def test_run_value_is_the_tail_mean_when_kept() -> None:
    assert noise.run_value(_entry("amp", 0.07, tail=[0.05, 0.06]), KEY) == pytest.approx(0.055)
    assert noise.run_value(_entry("amp", 0.07), KEY) == 0.07
    assert noise.run_value({"variant": "amp"}, KEY) is None


def test_tail_values_keep_only_checkpoints_holding_the_key() -> None:
    e = {"variant": "amp", "tail": [{K: 0.05}, {"other": 1.0}, {K: 0.07}]}
    assert noise.tail_values(e, KEY) == [0.05, 0.07]
    assert noise.run_value(e, KEY) == pytest.approx(0.06)
    assert noise.tail_values({"variant": "amp"}, KEY) == []


def test_tail_trend_is_the_slope_per_million_samples() -> None:
    e = {"variant": "amp", "tail": [{"samples": 4_000_000, K: 0.08},
                                    {"samples": 4_500_000, K: 0.07},
                                    {"samples": 5_000_000, K: 0.06}, {"samples": 5_000_000}]}
    assert noise.tail_trend(e, KEY) == pytest.approx(-0.02)
    assert noise.tail_trend({"variant": "amp", "tail": e["tail"][:1]}, KEY) is None
