"""Packed datasets: many humanoid28 clips with weights and a train/test split in one `.npz`.

Keys: format="motionprior-dataset", version=1; per clip (C,): names, sources, fps, loop,
weight, split ("train" | "test"), fixes (a JSON list each); starts (C+1,) frame offsets into
the concatenated frames root_pos (F,3), root_quat (F,4), joint_pos (F,28); report (JSON: what
`data build` saw, clip by clip). No pickles; written atomically; read as strictly as a clip.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from motionprior.characters.humanoid28 import NUM_DOF
from motionprior.motion import npz
from motionprior.motion.errors import MotionFileError
from motionprior.motion.motion import Motion
from motionprior.motion.validate import check_fps, check_frames, file_errors

FORMAT = "motionprior-dataset"
VERSION = 1
KEYS = ("format", "version", "names", "sources", "fps", "loop", "weight", "split", "fixes",
        "starts", "root_pos", "root_quat", "joint_pos", "report")
SPLITS = ("train", "test")


@dataclass(frozen=True)
class Dataset:
    motions: tuple[Motion, ...]
    weights: tuple[float, ...]
    splits: tuple[str, ...]
    report: dict

    def select(self, split: str) -> tuple[list[Motion], list[float]]:
        """The clips of one split and their weights."""
        keep = [i for i, s in enumerate(self.splits) if s == split]
        return [self.motions[i] for i in keep], [self.weights[i] for i in keep]


def save_dataset(data: Dataset, path: str | Path) -> Path:
    ms = data.motions
    starts = np.cumsum([0] + [m.num_frames for m in ms]).astype(np.int64)
    arrays = {
        "format": np.array(FORMAT), "version": np.array(VERSION, dtype=np.int64),
        "names": np.array([m.name for m in ms]), "sources": np.array([m.source for m in ms]),
        "fps": np.array([m.fps for m in ms], dtype=np.float64),
        "loop": np.array([bool(m.loop) for m in ms]),
        "weight": np.array(data.weights, dtype=np.float64), "split": np.array(data.splits),
        "fixes": np.array([json.dumps(list(m.fixes)) for m in ms]), "starts": starts,
        "root_pos": np.concatenate([m.root_pos for m in ms]),
        "root_quat": np.concatenate([m.root_quat for m in ms]),
        "joint_pos": np.concatenate([m.joint_pos for m in ms]),
        "report": np.array(json.dumps(data.report)),
    }
    return npz.write_atomic(path, arrays)


def is_dataset(path: str | Path) -> bool:
    """Whether an .npz file is a dataset (by its format key), without validating it."""
    try:
        with np.load(path, allow_pickle=False) as z:
            return "format" in z.files and z["format"].shape == () and str(z["format"]) == FORMAT
    except Exception:
        return False


def _vector(path: Path, data: dict, key: str, kinds: str, n: int) -> np.ndarray:
    arr = data[key]
    if arr.shape != (n,) or arr.dtype.kind not in kinds:
        raise MotionFileError(path, f"'{key}' must be ({n},) of kind {kinds!r}, got "
                              f"{arr.dtype} {arr.shape}")
    return arr


def load_dataset(path: str | Path) -> Dataset:
    path = Path(path)
    data = npz.read_members(path, KEYS, FORMAT)
    if npz.scalar(path, data, "format", "U") != FORMAT:
        raise MotionFileError(path, f"format is not {FORMAT!r}")
    if npz.scalar(path, data, "version", "iu") != VERSION:
        raise MotionFileError(path, f"dataset version is not {VERSION}; build it again")
    n = int(data["names"].shape[0]) if data["names"].ndim == 1 else -1
    if n < 1:
        raise MotionFileError(path, "'names' must be a non-empty list of clip names")
    names, sources = _vector(path, data, "names", "U", n), _vector(path, data, "sources", "U", n)
    fps, loop = _vector(path, data, "fps", "f", n), _vector(path, data, "loop", "b", n)
    weight, split = _vector(path, data, "weight", "f", n), _vector(path, data, "split", "U", n)
    fixes, starts = _vector(path, data, "fixes", "U", n), _vector(path, data, "starts", "i", n + 1)
    if not np.all(np.isfinite(weight)) or np.any(weight < 0):
        raise MotionFileError(path, "weights must be finite and >= 0")
    if bad := sorted(set(split.tolist()) - set(SPLITS)):
        raise MotionFileError(path, f"unknown split {bad[0]!r}; expected train or test")
    frames = [npz.frames(path, data, k, w) for k, w in (("root_pos", 3), ("root_quat", 4),
                                                          ("joint_pos", NUM_DOF))]
    total = frames[0].shape[0]
    if any(f.shape[0] != total for f in frames) or starts[0] != 0 or starts[-1] != total \
            or np.any(np.diff(starts) < 2):
        raise MotionFileError(path, f"'starts' {starts.tolist()[:6]}... do not cut the {total} "
                              "frames into clips of at least 2 frames")
    try:
        report = json.loads(npz.scalar(path, data, "report", "U"))
        fix_lists = [json.loads(f) for f in fixes]
    except json.JSONDecodeError as e:
        raise MotionFileError(path, f"a JSON field is invalid: {e.msg}") from None
    motions = []
    for i in range(n):
        a, b = int(starts[i]), int(starts[i + 1])
        where = f"{path}[{names[i]}]"
        rate = check_fps(where, float(fps[i]))
        check_frames(where, rate, *(f[a:b] for f in frames))
        with file_errors(path):
            motions.append(Motion(str(names[i]), str(sources[i]), rate, bool(loop[i]),
                                  *(f[a:b] for f in frames), fixes=tuple(fix_lists[i])))
    return Dataset(tuple(motions), tuple(float(w) for w in weight),
                   tuple(str(s) for s in split), report)
