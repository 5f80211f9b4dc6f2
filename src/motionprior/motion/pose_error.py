"""AMP pose error, time-aligned and under dynamic time warping (DTW).

The AMP paper (Peng et al. 2021) scores imitation with

    e_t = 1/J * sum_j || (x_t^j - x_t^root) - (x̂_t^j - x̂_t^root) ||_2

averaged over frames t, in metres. ``J`` counts **all** bodies, the root included, to match the
formula (and the AMP code) literally; the root's own term is zero by construction, so this is
``(J - 1) / J`` times the mean over non-root bodies.

Inputs are world body positions ``(T, J, 3)``; making them root-relative removes global
translation only (not heading), exactly as in the formula. `heading_frame` also removes each
frame's heading (for policies that turn on command, whose poses the formula would otherwise
score by the direction they face).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "dtw_align",
    "heading_frame",
    "dtw_pose_error",
    "pose_cost_matrix",
    "pose_error",
    "pose_error_per_frame",
]

# Bound the (rows, M, J, 3) temporary of the cost matrix to ~32 MB of float64.
_COST_CHUNK_ELEMENTS = 1 << 22


def _root_relative(x: np.ndarray, root: int, name: str) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 3 or x.shape[2] != 3:
        raise ValueError(f"{name} must have shape (T, J, 3), got {x.shape}")
    if x.shape[0] == 0 or x.shape[1] == 0:
        raise ValueError(f"{name} is empty: shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} contains NaN or inf")
    if not 0 <= root < x.shape[1]:
        raise ValueError(f"root index {root} out of range for {x.shape[1]} bodies")
    return x - x[:, root : root + 1]


def heading_frame(x: np.ndarray, root: int, left: int, right: int) -> np.ndarray:
    """Root-relative positions (T, J, 3), z up, turned about the vertical so that each frame's
    right-to-left axis (bodies `right` -> `left`, e.g. the hips) points along +y: the pose
    without its heading. Positions only, so it applies alike to simulated and reference bodies
    of any source."""
    p = _root_relative(x, root, "bodies")
    axis = p[:, left, :2] - p[:, right, :2]
    turn = np.pi / 2 - np.arctan2(axis[:, 1], axis[:, 0])  # takes the axis to +y
    c, s = np.cos(turn)[:, None], np.sin(turn)[:, None]
    out = p.copy()
    out[..., 0] = c * p[..., 0] - s * p[..., 1]
    out[..., 1] = s * p[..., 0] + c * p[..., 1]
    return out


def _validated_pair(pred: np.ndarray, ref: np.ndarray, root: int) -> tuple[np.ndarray, np.ndarray]:
    p = _root_relative(pred, root, "pred")
    r = _root_relative(ref, root, "ref")
    if p.shape[1] != r.shape[1]:
        raise ValueError(f"body count mismatch: pred has {p.shape[1]}, ref has {r.shape[1]}")
    return p, r


def pose_error_per_frame(pred: np.ndarray, ref: np.ndarray, root: int = 0) -> np.ndarray:
    """Per-frame AMP pose error ``e_t`` (T,) for time-aligned sequences of equal length."""
    p, r = _validated_pair(pred, ref, root)
    if p.shape[0] != r.shape[0]:
        raise ValueError(
            f"frame count mismatch: pred has {p.shape[0]}, ref has {r.shape[0]} "
            "(use dtw_pose_error for sequences of different length)"
        )
    return np.linalg.norm(p - r, axis=-1).mean(axis=-1)


def pose_error(pred: np.ndarray, ref: np.ndarray, root: int = 0) -> float:
    """Time-aligned AMP pose error: mean of ``e_t`` over frames, in the inputs' units."""
    return float(pose_error_per_frame(pred, ref, root).mean())


def pose_cost_matrix(pred: np.ndarray, ref: np.ndarray, root: int = 0) -> np.ndarray:
    """``C[i, j]`` = pose error between frame i of ``pred`` and frame j of ``ref``; (N, M)."""
    p, r = _validated_pair(pred, ref, root)
    return _cost_matrix(p, r)


def _cost_matrix(p: np.ndarray, r: np.ndarray) -> np.ndarray:
    n, m, j = p.shape[0], r.shape[0], p.shape[1]
    cost = np.empty((n, m))
    rows = max(1, _COST_CHUNK_ELEMENTS // (m * j * 3))
    for s in range(0, n, rows):
        diff = p[s : s + rows, None] - r[None]  # (rows, M, J, 3)
        cost[s : s + rows] = np.sqrt(np.einsum("abjk,abjk->abj", diff, diff)).mean(axis=-1)
    return cost


def _band_mask(n: int, m: int, window: int) -> np.ndarray:
    # Sakoe-Chiba band widened by the length difference (as in tslearn), so the end cell
    # (n-1, m-1) is always reachable: allowed iff lo <= i - j <= hi.
    i = np.arange(n)[:, None]
    j = np.arange(m)[None, :]
    lo = min(0, n - m) - window
    hi = max(0, n - m) + window
    return (i - j >= lo) & (i - j <= hi)


def _accumulate(cost: np.ndarray) -> np.ndarray:
    """Accumulated DTW cost ``D`` with one padding row/column of +inf.

    Sweeps anti-diagonals (i + j = d): every cell on one depends only on the two previous
    diagonals, so each sweep is a single vectorised step and the result is bit-identical to
    the textbook double loop, with N + M - 1 Python iterations instead of N * M.
    """
    n, m = cost.shape
    acc = np.full((n + 1, m + 1), np.inf)
    acc[0, 0] = 0.0
    flat = acc.reshape(-1)
    width = m + 1
    for d in range(n + m - 1):
        i = np.arange(max(0, d - m + 1), min(n, d + 1))  # 0-based cost rows on this diagonal
        cell = (i + 1) * width + (d - i + 1)  # flat index of acc[i + 1, j + 1]
        best = np.minimum(np.minimum(flat[cell - width - 1], flat[cell - width]), flat[cell - 1])
        flat[cell] = cost[i, d - i] + best
    return acc


def _backtrack(acc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    i, j = acc.shape[0] - 1, acc.shape[1] - 1
    path = [(i - 1, j - 1)]
    while (i, j) != (1, 1):
        # Ties prefer the diagonal step: the shorter of equally cheap paths.
        steps = ((i - 1, j - 1), (i - 1, j), (i, j - 1))
        i, j = min(steps, key=lambda s: acc[s])
        path.append((i - 1, j - 1))
    path_i, path_j = np.array(path[::-1], dtype=np.int64).T
    return path_i, path_j


def dtw_align(
    pred: np.ndarray, ref: np.ndarray, root: int = 0, window: int | None = None
) -> tuple[float, np.ndarray, np.ndarray]:
    """Align ``pred`` (N, J, 3) to ``ref`` (M, J, 3) by DTW on root-relative poses.

    Local cost is the AMP pose error between frames; steps are (1, 0), (0, 1) and (1, 1), and
    the path runs from (0, 0) to (N-1, M-1). ``window`` (frames, >= 0) restricts the path to a
    Sakoe-Chiba band ``min(0, N-M) - window <= i - j <= max(0, N-M) + window``; None means
    unconstrained. Returns ``(mean cost along the optimal path, path_i, path_j)``, where the mean
    is total cost / path length, so it is directly comparable to :func:`pose_error`.
    """
    p, r = _validated_pair(pred, ref, root)
    cost = _cost_matrix(p, r)
    if window is not None:
        if window < 0:
            raise ValueError(f"window must be >= 0, got {window}")
        cost = np.where(_band_mask(*cost.shape, window), cost, np.inf)
    path_i, path_j = _backtrack(_accumulate(cost))
    # Sum along the path rather than reading D[-1, -1]: same value, and clearly the path's own.
    return float(cost[path_i, path_j].mean()), path_i, path_j


def dtw_pose_error(
    pred: np.ndarray, ref: np.ndarray, root: int = 0, window: int | None = None
) -> float:
    """Mean pose error along the optimal DTW alignment; see :func:`dtw_align`."""
    return dtw_align(pred, ref, root, window)[0]
