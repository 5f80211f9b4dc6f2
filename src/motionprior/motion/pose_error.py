"""AMP pose error: time-aligned, and matched against a reference by phase-robust DTW.

The AMP paper (Peng et al. 2021) scores imitation with

    e_t = 1/J * sum_j || (x_t^j - x_t^root) - (x̂_t^j - x̂_t^root) ||_2

averaged over frames t, in metres. ``J`` counts **all** bodies, the root included, to match the
formula (and the AMP code) literally; the root's own term is zero by construction, so this is
``(J - 1) / J`` times the mean over non-root bodies.

Inputs are world body positions ``(T, J, 3)``; making them root-relative removes global
translation only (not heading), exactly as in the formula. `heading_frame` also removes each
frame's heading (for policies that turn on command, whose poses the formula would otherwise
score by the direction they face).

`reference_match` is the one score of a rollout (or any clip) against a reference clip, used by
evaluation, `compare`, `pose-error`, training's periodic evaluations and the viewers' overlays:

- the reference's body positions are resampled (linearly) to OVERSAMPLE times the rollout's
  rate, so clips at 30, 60 or 120 fps are one reference;
- a looping reference, or one whose last pose is within LOOP_CLOSURE_M of its first, is one
  periodic cycle, tiled: the reference index wraps, so any phase of any cycle can match;
- each rollout frame is matched to one reference sample by dynamic programming with a free
  start and end, advancing the reference STEP_MIN to STEP_MAX samples per rollout frame
  (half to twice the reference's speed; it never stands still, so a frozen character cannot
  match a walk by holding one pose);
- against a reference that does not loop, the rollout is cut by duration into segments half
  as long as the reference, each matched to its best stretch of it (open begin and end);
- the score is the mean Eq. 10 error over the rollout's frames (each counted once), in world
  axes or the heading frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from motionprior.characters.humanoid28 import BODY_NAMES

__all__ = [
    "LOOP_CLOSURE_M",
    "Reference",
    "heading_frame",
    "match_segments",
    "pose_cost_matrix",
    "pose_error",
    "pose_error_per_frame",
    "prepare_reference",
    "reference_error",
    "reference_match",
    "warped_match",
]

LOOP_CLOSURE_M = 0.04
"""A non-looping reference whose last pose is within this (Eq. 10, heading frame, metres) of
its first is scored as periodic: the ProtoMotions walk closes within 0.012 m, the DeepMimic
walk (declared looping) within 0.029 m; a clip that ends mid-cycle is far above it."""
OVERSAMPLE = 4
"""Reference samples per rollout frame: the phase is resolved to a quarter frame."""
STEP_MIN, STEP_MAX = 2, 8
"""Reference samples advanced per rollout frame: 0.5 to 2 times the reference's speed."""
HIPS = (BODY_NAMES.index("left_thigh"), BODY_NAMES.index("right_thigh"))
"""humanoid28's (left, right) hip bodies: the axis that `heading_frame` turns to +y."""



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
            "(use reference_match for sequences of different length)"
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
    # one batched distance matrix per body: a rollout against a long reference is
    # 600 x 2000 pairs of 15 bodies, which torch's cdist computes by matrix products on all
    # cores (numpy's (N, M, J, 3) temporary was 10x slower)
    pt = torch.from_numpy(np.ascontiguousarray(p.transpose(1, 0, 2)))
    rt = torch.from_numpy(np.ascontiguousarray(r.transpose(1, 0, 2)))
    return torch.cdist(pt, rt).mean(0).numpy()


def local(x: np.ndarray, hips: tuple[int, int] = HIPS) -> np.ndarray:
    """Body positions (T, J, 3) in each frame's heading frame (see heading_frame), with the
    (left, right) hip bodies `hips` (humanoid28's by default)."""
    return heading_frame(x, 0, *hips)


def warped_match(cost: np.ndarray, periodic: bool) -> tuple[float, np.ndarray]:
    """Cheapest path through ``cost`` (N rollout frames, M reference samples) that takes one
    reference sample per rollout frame, starting and ending anywhere, and advances STEP_MIN to
    STEP_MAX samples per frame (wrapping past the end when ``periodic``). Returns the path's
    total cost and its sample index per frame; (inf, -1s) when no path fits."""
    n, m = cost.shape
    steps = np.arange(STEP_MIN, STEP_MAX + 1)
    if periodic:  # predecessor sample of each (step, sample), wrapping
        pred = (np.arange(m)[None, :] - steps[:, None]) % m
    else:  # into acc padded with STEP_MAX infs in front: before sample 0 there is none
        pred = np.arange(m)[None, :] - steps[:, None] + STEP_MAX
    acc = cost[0].copy()
    back = np.zeros((n, m), dtype=np.int64)
    pad = np.full(STEP_MAX + m, np.inf)
    for i in range(1, n):
        if periodic:
            prev = acc[pred]
        else:
            pad[STEP_MAX:] = acc
            prev = pad[pred]
        k = np.argmin(prev, axis=0)  # the first minimum: ties keep the smaller step
        acc = cost[i] + prev[k, np.arange(m)]
        back[i] = steps[k]
    end = int(np.argmin(acc))
    if not np.isfinite(acc[end]):
        return float("inf"), np.full(n, -1, dtype=np.int64)
    path = np.empty(n, dtype=np.int64)
    path[-1] = end
    for i in range(n - 1, 0, -1):
        path[i - 1] = (path[i] - back[i, path[i]]) % m
    return float(acc[end]), path


@dataclass(frozen=True)
class Reference:
    """A reference clip prepared for `reference_match` at one rollout rate: root-relative body
    positions (world axes and heading frame) resampled to OVERSAMPLE samples a rollout frame;
    periodic references hold one cycle without its closing sample."""

    name: str
    rate: float
    """Rollout frames per second this reference was prepared for."""
    periodic: bool
    closure_m: float
    """Eq. 10 error (heading frame) between the clip's last and first poses."""
    duration: float
    world: np.ndarray
    heading: np.ndarray
    hips: tuple[int, int] = HIPS

    @property
    def scheme(self) -> str:
        """How rollouts are matched to it, in words (for reports and the CLI)."""
        if self.periodic:
            return f"tiled: a {self.duration:.3g} s cycle closing within {self.closure_m:.4f} m"
        return (f"not closing ({self.closure_m:.4f} m): matched by segments of "
                f"{self.duration / 2:.3g} s")


def prepare_reference(body_pos: np.ndarray, fps: float, loop: bool, rate: float,
                      name: str = "reference", hips: tuple[int, int] = HIPS) -> Reference:
    """`Reference` of world body positions (T, J, 3) at `fps` for rollouts at `rate` frames/s;
    `loop`: the clip is one closed cycle (its last frame is its first pose again); `hips`:
    the (left, right) hip bodies of the heading frame."""
    pos = np.asarray(body_pos, dtype=np.float64)
    _root_relative(pos, 0, f"{name} body positions")
    if len(pos) < 2:
        raise ValueError(f"{name}: a reference needs at least 2 frames, got {len(pos)}")
    if not (fps > 0 and rate > 0):
        raise ValueError(f"{name}: fps and rate must be positive, got {fps} and {rate}")
    duration = (len(pos) - 1) / fps
    ends = local(pos[[0, -1]], hips)
    closure = float(np.linalg.norm(ends[1] - ends[0], axis=-1).mean())
    periodic = loop or closure <= LOOP_CLOSURE_M
    if periodic:  # samples over [0, duration), the period spread evenly
        count = max(2, int(round(duration * rate * OVERSAMPLE)))
        times = np.arange(count) * (duration / count)
    else:
        times = np.arange(int(np.floor(duration * rate * OVERSAMPLE + 1e-9)) + 1) \
            / (rate * OVERSAMPLE)
    x = np.clip(times * fps, 0, len(pos) - 1)
    f0 = np.minimum(np.floor(x).astype(np.int64), len(pos) - 2)
    a = (x - f0)[:, None, None]
    samples = (1 - a) * pos[f0] + a * pos[f0 + 1]
    return Reference(name, float(rate), bool(periodic), closure, float(duration),
                     _root_relative(samples, 0, name), local(samples, hips), hips)


def match_segments(frames: int, ref: Reference) -> list[slice]:
    """The rollout's pieces matched separately: all of it against a periodic reference, else
    consecutive segments of half the reference's duration (the last one may be shorter)."""
    if ref.periodic:
        return [slice(0, frames)]
    length = max(1, int(np.floor(ref.duration / 2 * ref.rate + 1e-9)))
    return [slice(s, min(s + length, frames)) for s in range(0, frames, length)]


def reference_match(bodies: np.ndarray, ref: Reference, heading: bool = True
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame Eq. 10 errors (N,) of world body positions (N, J, 3) at `ref.rate` under the
    best match to `ref` (module docstring), and the matched reference sample of each frame
    (an index into `ref.world` / `ref.heading`). `heading`: in the heading frame, else world
    axes."""
    poses = local(bodies, ref.hips) if heading else _root_relative(bodies, 0, "bodies")
    target = ref.heading if heading else ref.world
    if poses.shape[1] != target.shape[1]:
        raise ValueError(f"body count mismatch: bodies have {poses.shape[1]}, reference "
                         f"{ref.name} has {target.shape[1]}")
    errors = np.empty(len(poses))
    index = np.empty(len(poses), dtype=np.int64)
    for seg in match_segments(len(poses), ref):
        cost = _cost_matrix(poses[seg], target)
        total, path = warped_match(cost, ref.periodic)
        if not np.isfinite(total):
            raise ValueError(f"reference {ref.name} is too short to match a rollout segment")
        errors[seg] = cost[np.arange(len(path)), path]
        index[seg] = path
    return errors, index


def reference_error(bodies: np.ndarray, ref: Reference, heading: bool = True) -> float:
    """Mean of `reference_match`'s per-frame errors: the pose error of a rollout against a
    reference, in metres."""
    return float(reference_match(bodies, ref, heading)[0].mean())
