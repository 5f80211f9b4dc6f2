"""Tests for the AMP pose error and the warped match under `reference_match` (its properties
on real clips are in test_pose_error_properties.py)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from motionprior.motion.pose_error import (
    STEP_MAX,
    STEP_MIN,
    heading_frame,
    pose_error,
    pose_error_per_frame,
    prepare_reference,
    reference_error,
    reference_match,
    warped_match,
)


def _two_body(offsets: list[list[float]], roots: list[list[float]] | None = None) -> np.ndarray:
    """(T, 2, 3): root at ``roots[t]`` (origin by default), body 1 at root + offsets[t]."""
    off = np.asarray(offsets, dtype=np.float64)
    root = np.zeros_like(off) if roots is None else np.asarray(roots, dtype=np.float64)
    return np.stack([root, root + off], axis=1)


def _walker(t: np.ndarray) -> np.ndarray:
    """3-body walker: root advances along x, two limbs swing sinusoidally (period 40 frames)."""
    w = 2 * np.pi / 40
    root = np.stack([0.02 * t, np.zeros_like(t), np.full_like(t, 0.9)], axis=-1)
    arm = np.stack([0.3 * np.sin(w * t), 0.2 + 0 * t, 0.4 + 0.05 * np.cos(w * t)], axis=-1)
    leg = np.stack([0.4 * np.sin(w * t + np.pi), -0.1 + 0 * t, -0.8 + 0 * t], axis=-1)
    return np.stack([root, root + arm, root + leg], axis=1)


# --------------------------------------------------------------------------- time-aligned


def test_hand_computed_two_body() -> None:
    pred = _two_body([[1, 0, 0], [0, 1, 0]])
    ref = _two_body([[1, 3, 4], [0, 1, 0]])  # frame 0: body off by (0, 3, 4), i.e. 5 m
    # Divide by J = 2 (root included): e_0 = (0 + 5) / 2, e_1 = 0.
    np.testing.assert_allclose(pose_error_per_frame(pred, ref), [2.5, 0.0])
    assert pose_error(pred, ref) == pytest.approx(1.25)


def test_root_index_other_than_zero() -> None:
    pred = _two_body([[1, 0, 0]])[:, ::-1]  # root now at index 1
    ref = _two_body([[1, 0, 2]])[:, ::-1]
    assert pose_error(pred, ref, root=1) == pytest.approx(1.0)  # (2 + 0) / 2
    # Relative to body 0 instead, the *root* is what is displaced: same distance.
    assert pose_error(pred, ref, root=0) == pytest.approx(1.0)


def test_identical_is_zero() -> None:
    x = _walker(np.arange(50.0))
    assert pose_error(x, x) == 0.0


def test_translated_copy_is_zero() -> None:
    x = _walker(np.arange(50.0))
    drift = np.linspace(0, 5, 50)[:, None, None] * np.array([1.0, -2.0, 0.5])
    moved = x + drift + np.array([10.0, 3.0, -1.0])  # root moves, bodies rigidly follow
    assert pose_error(x, moved) < 1e-12
    # Sanity: the same translation applied to a single non-root body is not ignored.
    bent = x.copy()
    bent[:, 2, 1] += 0.3
    assert pose_error(x, bent) == pytest.approx(0.1)  # 0.3 / J with J = 3


# --------------------------------------------------------------------------- warped match


def _brute_force(cost: np.ndarray, periodic: bool) -> float:
    """Every start and every sequence of steps, enumerated: the independent reference."""
    n, m = cost.shape
    best = np.inf
    for start in range(m):
        for steps in itertools.product(range(STEP_MIN, STEP_MAX + 1), repeat=n - 1):
            j = start + np.concatenate([[0], np.cumsum(steps)]).astype(int)
            if not periodic and j[-1] >= m:
                continue
            best = min(best, cost[np.arange(n), j % m].sum())
    return best


def test_warped_match_equals_brute_force_and_its_path_is_valid() -> None:
    rng = np.random.default_rng(1)
    for n, m, periodic in [(1, 5, False), (3, 20, False), (4, 30, False), (3, 9, True),
                           (4, 13, True), (2, 2, False)]:
        cost = rng.uniform(size=(n, m))
        total, path = warped_match(cost, periodic)
        want = _brute_force(cost, periodic)
        if not np.isfinite(want):
            assert total == np.inf and (path == -1).all()
            continue
        assert total == pytest.approx(want, rel=1e-12)
        assert cost[np.arange(n), path].sum() == pytest.approx(total, rel=1e-12)
        steps = np.diff(path) % m if periodic else np.diff(path)
        assert np.all((steps >= STEP_MIN) & (steps <= STEP_MAX))


def test_hand_worked_warped_match() -> None:
    # 3 frames against 12 samples, cost 0 on a path 1 -> 4 -> 10 (steps 3 and 6), 1 elsewhere:
    # the free start finds it; a path needing a step of 9 (> STEP_MAX) is not allowed
    cost = np.ones((3, 12))
    cost[0, 1] = cost[1, 4] = cost[2, 10] = 0.0
    total, path = warped_match(cost, periodic=False)
    assert total == 0.0 and path.tolist() == [1, 4, 10]
    cost = np.ones((2, 12))
    cost[0, 1] = cost[1, 10] = 0.0
    assert warped_match(cost, periodic=False)[0] == 1.0
    # periodic: the path may wrap from sample 10 to sample 2 (a step of 4 around 12)
    cost = np.ones((2, 12))
    cost[0, 10] = cost[1, 2] = 0.0
    assert warped_match(cost, periodic=True) == (0.0, pytest.approx(np.array([10, 2])))
    assert warped_match(cost, periodic=False)[0] == 1.0


def test_walker_against_itself_at_any_phase() -> None:
    # a 40-frame cycle (closed: frame 40 is frame 0) tiled; rollouts from 8 phases at the rate
    cycle = _walker(np.arange(41.0))
    ref = prepare_reference(cycle, fps=30.0, loop=True, rate=30.0, hips=(1, 2))
    assert ref.periodic and ref.world.shape == (160, 3, 3)
    for k in range(8):
        roll = _walker(np.arange(200.0) + 5 * k + 0.5)
        assert reference_error(roll, ref, heading=False) < 2e-3
    # not looping and cut at 30 of 40 frames: matched by segments of half its length
    cut = prepare_reference(cycle[:31], fps=30.0, loop=False, rate=30.0, hips=(1, 2))
    assert not cut.periodic and cut.closure_m > 0.1
    errors, _ = reference_match(_walker(np.arange(100.0)), cut, heading=False)
    assert errors.shape == (100,) and errors.mean() > 1e-3


def test_reference_validation() -> None:
    with pytest.raises(ValueError, match="at least 2 frames"):
        prepare_reference(np.zeros((1, 3, 3)), 30.0, False, 30.0, hips=(1, 2))
    with pytest.raises(ValueError, match="NaN"):
        prepare_reference(np.full((5, 3, 3), np.nan), 30.0, False, 30.0, hips=(1, 2))
    with pytest.raises(ValueError, match="positive"):
        prepare_reference(np.zeros((5, 3, 3)), 0.0, False, 30.0, hips=(1, 2))
    ref = prepare_reference(_walker(np.arange(41.0)), 30.0, True, 30.0, hips=(1, 2))
    with pytest.raises(ValueError, match="body count mismatch"):
        reference_match(np.zeros((4, 5, 3)), ref, heading=False)


# --------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("pred", "ref", "kwargs", "message"),
    [
        (np.zeros((3, 2, 3)), np.zeros((4, 2, 3)), {}, "frame count mismatch"),
        (np.zeros((3, 2, 3)), np.zeros((3, 3, 3)), {}, "body count mismatch"),
        (np.zeros((3, 2)), np.zeros((3, 2, 3)), {}, r"pred must have shape \(T, J, 3\)"),
        (np.zeros((3, 2, 3)), np.zeros((3, 2, 2)), {}, r"ref must have shape"),
        (np.zeros((0, 2, 3)), np.zeros((0, 2, 3)), {}, "pred is empty"),
        (np.zeros((3, 0, 3)), np.zeros((3, 0, 3)), {}, "pred is empty"),
        (np.full((3, 2, 3), np.nan), np.zeros((3, 2, 3)), {}, "pred contains NaN"),
        (np.zeros((3, 2, 3)), np.full((3, 2, 3), np.inf), {}, "ref contains NaN or inf"),
        (np.zeros((3, 2, 3)), np.zeros((3, 2, 3)), {"root": 2}, "root index 2 out of range"),
        (np.zeros((3, 2, 3)), np.zeros((3, 2, 3)), {"root": -1}, "root index -1"),
    ],
)
def test_validation(pred: np.ndarray, ref: np.ndarray, kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        pose_error(pred, ref, **kwargs)


def _yaw(x: np.ndarray, angles: np.ndarray) -> np.ndarray:
    c, s = np.cos(angles)[:, None], np.sin(angles)[:, None]
    out = x.copy()
    out[..., 0], out[..., 1] = c * x[..., 0] - s * x[..., 1], s * x[..., 0] + c * x[..., 1]
    return out


def test_heading_frame_removes_each_frames_heading_only() -> None:
    rng = np.random.default_rng(3)
    poses = rng.normal(size=(40, 6, 3))
    turned = _yaw(poses, rng.uniform(-np.pi, np.pi, 40)) + np.array([2.0, -1.0, 0.3])
    # the AMP formula (world axes) scores the turn; the heading frame does not
    assert pose_error(turned, poses) > 0.5
    local, local_turned = heading_frame(poses, 0, 1, 2), heading_frame(turned, 0, 1, 2)
    np.testing.assert_allclose(local_turned, local, atol=1e-12)
    assert pose_error(local_turned, local) < 1e-12
    # hand-checked: root at the origin, hip axis (right -> left) along +y, heights unchanged
    axis = local[:, 1, :2] - local[:, 2, :2]
    np.testing.assert_allclose(axis[:, 0], 0.0, atol=1e-12)
    assert np.all(axis[:, 1] > 0)
    np.testing.assert_allclose(local[:, 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(local[..., 2], poses[..., 2] - poses[:, :1, 2])
    # a real pose difference survives: lifting one body by 6 cm adds 6/6 = 1 cm
    lifted = turned.copy()
    lifted[:, 4, 2] += 0.06
    assert pose_error(heading_frame(lifted, 0, 1, 2), local) == pytest.approx(0.01)
