"""Dataset manifests: which clips, from where, how weighted, trimmed, mirrored and split.

```yaml
root: ../../../shared/data/cmu     # folder of globs and relative files (default: this file's)
test_fraction: 0.25                 # clips drawn for the test split (default 0)
seed: 0                             # of that draw (by clip name, so stable as clips come and go)
body_model: models/smplh_neutral.npz  # AMASS clips: the SMPL-H/X model (.npz) of their betas
clips:
  - glob: "*_01.bvh"                # or file: PATH_OR_BUILTIN_NAME (exactly one of the two)
    weight: 1.0                     # per matched clip (default 1)
    trim: [0.1, null]               # seconds kept: [start, end]; null = the clip's own end
    mirror: true                    # also add the left/right mirror (same weight and split)
    split: train                    # force the split of these clips (default: drawn)
    scale: 0.0564                   # BVH: metres per file unit (default: detected)
    ground: clip                    # put the lowest foot point on the floor: once (clip) or
                                    # every frame (frame), after trimming; default: as is
```
Strict: unknown keys, wrong types and globs matching nothing are errors naming the manifest
and the entry.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from motionprior.motion.errors import MotionFileError
from motionprior.motion.io import builtin_clips
from motionprior.motion.validate import did_you_mean
from motionprior.motion.yaml_input import check_mapping, finite_number, read_yaml

TOP_KEYS = ("root", "test_fraction", "seed", "body_model", "clips")
ENTRY_KEYS = ("glob", "file", "weight", "trim", "mirror", "split", "scale", "ground")


@dataclass(frozen=True)
class ClipSpec:
    source: str  # a file path or a built-in clip name
    weight: float = 1.0
    trim: tuple[float, float | None] | None = None
    mirror: bool = False
    split: str | None = None
    scale: float | None = None
    ground: str | None = None  # health.ground mode: "clip" or "frame"


@dataclass(frozen=True)
class Manifest:
    path: Path
    root: Path  # folder of the globs and relative files; clip names are relative to it
    clips: tuple[ClipSpec, ...]
    test_fraction: float = 0.0
    seed: int = 0
    body_model: Path | None = None


def _entry(path: Path, root: Path, i: int, item: object) -> list[ClipSpec]:
    where = f"clips[{i}]"
    item = check_mapping(path, where, item, ENTRY_KEYS, "{glob: '*.bvh'}")
    if ("glob" in item) == ("file" in item):
        raise MotionFileError(path, f"{where} needs exactly one of 'glob' and 'file'")
    weight = finite_number(path, where, "weight", item.get("weight", 1.0))
    trim = item.get("trim")
    if trim is not None:
        if not isinstance(trim, list) or len(trim) != 2:
            raise MotionFileError(path, f"{where}: 'trim' must be [start, end] in seconds")
        start = finite_number(path, where, "trim start", trim[0])
        end = None if trim[1] is None else finite_number(path, where, "trim end", trim[1])
        if end is not None and end <= start:
            raise MotionFileError(path, f"{where}: 'trim' end {end} is not after its start")
        trim = (start, end)
    mirror = item.get("mirror", False)
    if not isinstance(mirror, bool):
        raise MotionFileError(path, f"{where}: 'mirror' must be true or false")
    split = item.get("split")
    if split not in (None, "train", "test"):
        raise MotionFileError(path, f"{where}: 'split' must be train or test, got {split!r}")
    scale = item.get("scale")
    if scale is not None:
        scale = finite_number(path, where, "scale", scale, 1e-9)
    ground = item.get("ground")
    if ground not in (None, "clip", "frame"):
        raise MotionFileError(path, f"{where}: 'ground' must be clip or frame, got {ground!r}")
    if "file" in item:
        f = item["file"]
        if not isinstance(f, str) or not f or "\0" in f:
            raise MotionFileError(path, f"{where}: 'file' must be a path or a clip name, got "
                                  f"{type(f).__name__} {f!r:.40}")
        sources = [f if f in builtin_clips() and not (root / f).exists() else str(root / f)]
    else:
        pattern = item["glob"]
        if not isinstance(pattern, str) or not pattern:
            raise MotionFileError(path, f"{where}: 'glob' must be a pattern like '*.bvh'")
        sources = [str(p) for p in sorted(root.glob(pattern)) if p.is_file()]
        if not sources:
            raise MotionFileError(path, f"{where}: glob {pattern!r} matches no file under "
                                  f"{root}")
    return [ClipSpec(s, weight, trim, mirror, split, scale, ground) for s in sources]


def read_dataset_manifest(path: str | Path) -> Manifest:
    path = Path(path)
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise MotionFileError(path, "a dataset manifest is a mapping with a 'clips' list")
    if "motions" in data:  # the motion library's own list, before there was one format
        raise MotionFileError(path, "'motions:' is the old manifest format; list the clips "
                              "under 'clips:' as {file: NAME_OR_PATH, weight: W} (see "
                              "configs/datasets/cmu_walks.yaml)")
    for key in data:
        if key not in TOP_KEYS:
            raise MotionFileError(path, f"unknown key {key!r}{did_you_mean(key, TOP_KEYS)}")
    root = data.get("root", ".")
    if not isinstance(root, str):
        raise MotionFileError(path, "'root' must be a folder path")
    root = (path.parent / root).resolve()
    if not root.is_dir():
        raise MotionFileError(path, f"'root' {root} is not a folder")
    fraction = finite_number(path, "manifest", "test_fraction", data.get("test_fraction", 0.0))
    if fraction >= 1:
        raise MotionFileError(path, "'test_fraction' must be below 1")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise MotionFileError(path, f"'seed' must be an integer, got {seed!r}")
    body_model = data.get("body_model")
    if body_model is not None:
        if not isinstance(body_model, str):
            raise MotionFileError(path, "'body_model' must be a file path")
        body_model = (path.parent / body_model).resolve()
        if not body_model.is_file():
            raise MotionFileError(path, f"'body_model' {body_model} is not a file")
    items = data.get("clips")
    if not isinstance(items, list) or not items:
        raise MotionFileError(path, "'clips' must be a non-empty list")
    clips = [c for i, item in enumerate(items) for c in _entry(path, root, i, item)]
    return Manifest(path, root, tuple(clips), fraction, seed, body_model)
