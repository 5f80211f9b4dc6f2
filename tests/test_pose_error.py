"""Tests for the AMP pose error and its DTW variant."""

from __future__ import annotations

import numpy as np
import pytest

from motionprior.motion.pose_error import (
    dtw_align,
    dtw_pose_error,
    heading_frame,
    pose_cost_matrix,
    pose_error,
    pose_error_per_frame,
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


def _naive_dtw(cost: np.ndarray) -> float:
    """Textbook O(NM) double loop, as an independent reference for the accumulated cost."""
    n, m = cost.shape
    acc = np.full((n + 1, m + 1), np.inf)
    acc[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            acc[i, j] = cost[i - 1, j - 1] + min(acc[i - 1, j], acc[i, j - 1], acc[i - 1, j - 1])
    return float(acc[n, m])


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
    assert dtw_pose_error(x, x) == 0.0


def test_translated_copy_is_zero() -> None:
    x = _walker(np.arange(50.0))
    drift = np.linspace(0, 5, 50)[:, None, None] * np.array([1.0, -2.0, 0.5])
    moved = x + drift + np.array([10.0, 3.0, -1.0])  # root moves, bodies rigidly follow
    assert pose_error(x, moved) < 1e-12
    # Sanity: the same translation applied to a single non-root body is not ignored.
    bent = x.copy()
    bent[:, 2, 1] += 0.3
    assert pose_error(x, bent) == pytest.approx(0.1)  # 0.3 / J with J = 3


# --------------------------------------------------------------------------- DTW


def test_hand_worked_3x3_dtw() -> None:
    # Body-1 x offsets a = (0, 2, 6) vs b = (0, 6, 6) give C = |a_i - b_j| / 2:
    #   [[0, 3, 3],
    #    [1, 2, 2],
    #    [3, 0, 0]]
    # Accumulated D = [[0, 3, 6], [1, 2, 4], [4, 1, 1]]; the unique optimal path is
    # (0,0) -> (1,0) -> (2,1) -> (2,2) with total 0 + 1 + 0 + 0 = 1 over 4 cells.
    pred = _two_body([[0, 0, 0], [2, 0, 0], [6, 0, 0]])
    ref = _two_body([[0, 0, 0], [6, 0, 0], [6, 0, 0]])
    np.testing.assert_allclose(pose_cost_matrix(pred, ref), [[0, 3, 3], [1, 2, 2], [3, 0, 0]])
    cost, pi, pj = dtw_align(pred, ref)
    np.testing.assert_array_equal(pi, [0, 1, 2, 2])
    np.testing.assert_array_equal(pj, [0, 0, 1, 2])
    assert cost == pytest.approx(0.25)
    assert pose_error(pred, ref) == pytest.approx(2 / 3)  # diagonal: (0 + 2 + 0) / 3


def test_time_shift_with_held_ends_is_exactly_zero() -> None:
    # Motion that holds its first and last pose: delaying it 5 frames keeps every frame of
    # one sequence present in the other, so DTW must find a zero-cost alignment.
    t = np.clip(np.arange(80.0) - 10, 0, 60)
    a = _walker(t)
    b = _walker(np.clip(np.arange(80.0) - 15, 0, 60))
    assert dtw_pose_error(a, b) < 1e-9
    assert pose_error(a, b) > 0.02


def test_time_shifted_periodic_motion() -> None:
    walk = _walker(np.arange(125.0))
    pred, ref = walk[:-5], walk[5:]  # shifted 5 frames, trimmed to the overlap
    aligned = pose_error(pred, ref)
    warped, pi, pj = dtw_align(pred, ref)
    assert aligned > 0.05
    # Only the 5 unmatched frames at each end cost anything; the middle matches exactly.
    assert warped < 0.1 * aligned
    middle = (pi >= 5) & (pj < len(ref) - 5)
    np.testing.assert_array_equal(pi[middle] - pj[middle], 5)


def test_dtw_never_exceeds_time_aligned() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        a = rng.normal(size=(12, 4, 3))
        b = a + rng.normal(scale=0.3, size=a.shape)
        assert dtw_pose_error(a, b) <= pose_error(a, b) + 1e-12


def test_matches_naive_dp_and_path_is_valid() -> None:
    rng = np.random.default_rng(1)
    for n, m in [(1, 1), (1, 5), (6, 1), (7, 11), (13, 9)]:
        a = rng.normal(size=(n, 3, 3))
        b = rng.normal(size=(m, 3, 3))
        cost, pi, pj = dtw_align(a, b)
        c = pose_cost_matrix(a, b)
        assert c[pi, pj].sum() == pytest.approx(_naive_dtw(c), rel=1e-12)
        assert cost == pytest.approx(c[pi, pj].sum() / len(pi))
        assert (pi[0], pj[0], pi[-1], pj[-1]) == (0, 0, n - 1, m - 1)
        steps = np.stack([np.diff(pi), np.diff(pj)], axis=1)
        assert {tuple(s) for s in steps} <= {(1, 0), (0, 1), (1, 1)}


def test_window() -> None:
    rng = np.random.default_rng(2)
    a = rng.normal(size=(10, 3, 3))
    b = rng.normal(size=(10, 3, 3))
    # A zero-width band on equal lengths allows only the diagonal.
    assert dtw_pose_error(a, b, window=0) == pytest.approx(pose_error(a, b))
    _, pi, pj = dtw_align(a, b, window=2)
    assert np.all(np.abs(pi - pj) <= 2)
    assert dtw_pose_error(a, b, window=2) >= dtw_pose_error(a, b) - 1e-12
    # Unequal lengths stay feasible: the band is widened by the length difference.
    cost, pi, pj = dtw_align(a[:6], b, window=0)
    assert np.isfinite(cost) and np.all((pi - pj >= -4) & (pi - pj <= 0))
    with pytest.raises(ValueError, match="window"):
        dtw_align(a, b, window=-1)


def test_600x600_aligns_a_time_shifted_copy_exactly() -> None:
    # a 20 s episode at 30 Hz against a copy delayed by 5 frames: DTW finds the shift
    rng = np.random.default_rng(3)
    a = np.cumsum(rng.normal(size=(605, 15, 3)), axis=0)
    _, pi, pj = dtw_align(a[5:], a[:600])
    pairs = set(zip(pi.tolist(), pj.tolist(), strict=True))
    assert {(i, i + 5) for i in range(595)} <= pairs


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


def test_dtw_validation_allows_length_mismatch_only() -> None:
    assert dtw_pose_error(np.zeros((3, 2, 3)), np.zeros((5, 2, 3))) == 0.0
    with pytest.raises(ValueError, match="body count mismatch"):
        dtw_pose_error(np.zeros((3, 2, 3)), np.zeros((3, 4, 3)))
    with pytest.raises(ValueError, match="NaN"):
        dtw_pose_error(np.zeros((3, 2, 3)), np.full((5, 2, 3), np.nan))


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
