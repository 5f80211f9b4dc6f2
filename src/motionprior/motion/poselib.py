"""Safe reader for poselib ``SkeletonMotion`` ``.npy`` files (IsaacGymEnvs AMP, ProtoMotions).

poselib saves ``motion.to_dict()`` with ``np.save``, i.e. a 0-d object array whose payload is a
pickle. ``np.load(allow_pickle=True)`` would unpickle it with the stock unpickler, which can run
arbitrary code named by the file. Here the ``.npy`` header is parsed by hand and the payload is
read by :class:`_SafeUnpickler`, which resolves only the few numpy/collections callables such files
need and refuses everything else, so loading a file never executes code from it.

This module deliberately depends on numpy alone (no torch, no mujoco).
"""

from __future__ import annotations

import collections
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy._core.multiarray as _multiarray
from numpy.lib import format as npy_format

from motionprior.motion.errors import MotionFileError
from motionprior.motion.quat import (
    MIN_NORM,
    quat_conjugate,
    quat_mul,
    quat_normalize,
    quat_rotate,
)
from motionprior.motion.validate import MAX_FRAMES, check_fps, file_errors

__all__ = ["MotionFileError", "PoselibClip", "load_poselib", "read_poselib_dict"]

# Real pickles build arrays as ``_reconstruct(ndarray, (0,), b'b')`` and then fill them via
# __setstate__; refusing big initial shapes stops a file from making us allocate huge buffers.
_MAX_RECONSTRUCT_ELEMENTS = 1 << 16
# Unit quaternions in the shipped files deviate by <1e-5 (ProtoMotions rounds to 5 decimals);
# anything far off is corrupt data rather than rounding.
_QUAT_NORM_TOL = 1e-2


def _safe_reconstruct(subtype: Any, shape: Any, dtype: Any) -> np.ndarray:
    if subtype is not np.ndarray:
        raise pickle.UnpicklingError(f"_reconstruct of {subtype!r} is not allowed")
    if int(np.prod(shape)) > _MAX_RECONSTRUCT_ELEMENTS:
        raise pickle.UnpicklingError(f"_reconstruct with initial shape {shape!r} is too large")
    return _multiarray._reconstruct(np.ndarray, shape, dtype)


def _safe_dtype(spec: Any, align: bool = False, copy: bool = False) -> np.dtype:
    # Pickled dtypes are always rebuilt from a short type string such as 'f4' or 'O8'.
    if not isinstance(spec, str):
        raise pickle.UnpicklingError(f"numpy.dtype from {type(spec).__name__} is not allowed")
    return np.dtype(spec, bool(align), bool(copy))


# numpy < 2 pickles name ``numpy.core``, numpy >= 2 ``numpy._core``; both map to the same
# functions, and importing the deprecated ``numpy.core`` is avoided altogether.
_ALLOWED: dict[tuple[str, str], Any] = {
    ("numpy.core.multiarray", "_reconstruct"): _safe_reconstruct,
    ("numpy._core.multiarray", "_reconstruct"): _safe_reconstruct,
    ("numpy.core.multiarray", "scalar"): _multiarray.scalar,
    ("numpy._core.multiarray", "scalar"): _multiarray.scalar,
    ("numpy", "ndarray"): np.ndarray,
    ("numpy", "dtype"): _safe_dtype,
    ("collections", "OrderedDict"): collections.OrderedDict,
}


class _SafeUnpickler(pickle.Unpickler):
    """Unpickler that resolves only the globals listed in ``_ALLOWED``."""

    def __init__(self, file: Any, path: Path) -> None:
        super().__init__(file, encoding="latin1")  # latin1 lets Python 2 numpy pickles decode
        self._path = path

    def find_class(self, module: str, name: str) -> Any:
        try:
            return _ALLOWED[(module, name)]
        except KeyError:
            raise MotionFileError(
                self._path, f"refusing to unpickle disallowed global {module}.{name}"
            ) from None

    def persistent_load(self, pid: Any) -> Any:
        raise MotionFileError(self._path, "refusing pickle persistent id")


def read_poselib_dict(path: str | Path) -> dict[str, Any]:
    """Read the raw ``to_dict()`` payload of a poselib ``.npy`` file without executing code."""
    path = Path(path)
    try:
        with path.open("rb") as f:
            try:
                version = npy_format.read_magic(f)
                if version == (1, 0):
                    shape, _, dtype = npy_format.read_array_header_1_0(f)
                elif version == (2, 0):
                    shape, _, dtype = npy_format.read_array_header_2_0(f)
                else:
                    raise MotionFileError(path, f"unsupported .npy format version {version}")
            except MotionFileError:
                raise
            except Exception as e:  # numpy raises ValueError/SyntaxError on bad headers
                raise MotionFileError(path, f"not a valid .npy file ({e})") from e
            if dtype != np.dtype(object) or shape != ():
                raise MotionFileError(
                    path,
                    f"expected a pickled 0-d object array, got dtype {dtype} shape {shape}",
                )
            try:
                obj = _SafeUnpickler(f, path).load()
            except MotionFileError:
                raise
            except Exception as e:  # truncation (EOFError), bad opcodes, bad numpy state, ...
                raise MotionFileError(
                    path, f"corrupt pickle payload ({type(e).__name__}: {e})"
                ) from e
    except OSError as e:
        raise MotionFileError(path, f"cannot read file ({e.strerror or e})") from e
    if isinstance(obj, np.ndarray) and obj.dtype == object and obj.shape == ():
        obj = obj.item()
    if not isinstance(obj, dict):
        raise MotionFileError(path, f"payload is {type(obj).__name__}, expected a dict")
    return obj


@dataclass(frozen=True, eq=False)
class PoselibClip:
    """A poselib SkeletonMotion in float64, with scalar-first (w, x, y, z) quaternions.

    Rotations are always local (relative to the parent body); ``source_is_local`` records what
    the file stored. Bodies are topologically ordered: ``parents[0] == -1`` and
    ``0 <= parents[j] < j`` for every other body.
    """

    name: str
    fps: float
    node_names: list[str]
    parents: np.ndarray  # (J,) int64
    local_translation: np.ndarray  # (J, 3) body offset in its parent's frame
    local_rotation: np.ndarray  # (T, J, 4) wxyz
    root_translation: np.ndarray  # (T, 3)
    source_is_local: bool

    @property
    def num_frames(self) -> int:
        return int(self.local_rotation.shape[0])

    @property
    def num_bodies(self) -> int:
        return len(self.node_names)

    @property
    def duration(self) -> float:
        """Seconds spanned from the first to the last frame."""
        return (self.num_frames - 1) / self.fps

    def global_transforms(self) -> tuple[np.ndarray, np.ndarray]:
        """Forward kinematics as poselib defines it: world positions (T, J, 3), quats (T, J, 4).

        The root's local translation is ignored in favour of ``root_translation``, as in poselib.
        """
        return _forward_kinematics(
            self.parents, self.local_translation, self.local_rotation, self.root_translation
        )


def _forward_kinematics(
    parents: np.ndarray, offsets: np.ndarray, local_rot: np.ndarray, root_pos: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    pos = np.empty(local_rot.shape[:-1] + (3,))
    rot = np.empty(local_rot.shape)
    pos[:, 0] = root_pos
    rot[:, 0] = local_rot[:, 0]
    # Parents precede children, so one pass over bodies (vectorised over frames) suffices.
    for j in range(1, len(parents)):
        p = parents[j]
        rot[:, j] = quat_mul(rot[:, p], local_rot[:, j])
        pos[:, j] = pos[:, p] + quat_rotate(rot[:, p], offsets[j])
    return pos, rot


def global_to_local(parents: np.ndarray, global_rot: np.ndarray) -> np.ndarray:
    """Local rotations from world ones: ``local_j = conj(global_parent) * global_j``."""
    local = np.array(global_rot, dtype=np.float64, copy=True)
    local[..., 1:, :] = quat_mul(
        quat_conjugate(global_rot[..., parents[1:], :]), global_rot[..., 1:, :]
    )
    return local


def _xyzw_to_wxyz(q: np.ndarray) -> np.ndarray:
    return np.concatenate((q[..., 3:4], q[..., :3]), axis=-1)


def _array(path: Path, d: dict[str, Any], key: str, ndim: int) -> np.ndarray:
    """Fetch ``d[key]`` (poselib wraps tensors as ``{'arr': ndarray, 'context': ...}``)."""
    if key not in d:
        raise MotionFileError(path, f"missing key '{key}'")
    value = d[key]
    if isinstance(value, dict):
        if "arr" not in value:
            raise MotionFileError(path, f"key '{key}' has no 'arr' entry")
        value = value["arr"]
    if not isinstance(value, np.ndarray) or value.dtype.kind not in "biuf":
        raise MotionFileError(path, f"'{key}' is not a numeric array")
    if value.ndim != ndim:
        raise MotionFileError(path, f"'{key}' has shape {value.shape}, expected {ndim} dims")
    value = value.astype(np.float64) if value.dtype.kind == "f" else value
    if not np.all(np.isfinite(value)):
        raise MotionFileError(path, f"'{key}' contains NaN or inf")
    return value


def _fps(path: Path, d: dict[str, Any]) -> float:
    if "fps" not in d:
        raise MotionFileError(path, "missing key 'fps'")
    raw = d["fps"]  # int, float, numpy scalar or 0-d array depending on the exporter
    if isinstance(raw, dict):
        raw = raw.get("arr")
    arr = np.asarray(raw)
    if arr.dtype.kind not in "iuf" or arr.size != 1:
        raise MotionFileError(path, f"fps {raw!r} is not a number")
    return check_fps(path, float(arr.reshape(())))


def _skeleton(path: Path, d: dict[str, Any]) -> tuple[list[str], np.ndarray, np.ndarray]:
    tree = d.get("skeleton_tree")
    if not isinstance(tree, dict):
        raise MotionFileError(path, "missing or malformed 'skeleton_tree'")
    names = tree.get("node_names")
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise MotionFileError(path, "skeleton_tree.node_names must be a non-empty list of str")
    if len(set(names)) != len(names):
        raise MotionFileError(path, "skeleton_tree.node_names has duplicates")
    num = len(names)
    parents = _array(path, tree, "parent_indices", 1)
    if parents.dtype.kind not in "iu" or parents.shape != (num,):
        raise MotionFileError(
            path, f"parent_indices must be {num} integers, got {parents.dtype} {parents.shape}"
        )
    parents = parents.astype(np.int64)
    if parents[0] != -1 or np.any(parents[1:] < 0) or np.any(parents[1:] >= np.arange(1, num)):
        raise MotionFileError(
            path,
            f"parent_indices {parents.tolist()} are not a tree rooted at body 0 "
            "with parents listed before children",
        )
    offsets = _array(path, tree, "local_translation", 2)
    if offsets.shape != (num, 3):
        raise MotionFileError(
            path, f"local_translation has shape {offsets.shape}, expected ({num}, 3)"
        )
    return names, parents, offsets.astype(np.float64)


def load_poselib(path: str | Path) -> PoselibClip:
    """Load and validate a poselib SkeletonMotion ``.npy`` file; raises :class:`MotionFileError`."""
    path = Path(path)
    d = read_poselib_dict(path)
    kind = d.get("__name__", "SkeletonMotion")
    if not isinstance(kind, str) or kind != "SkeletonMotion":  # an array would compare per item
        raise MotionFileError(path, f"expected a SkeletonMotion, file holds {kind!r}")
    names, parents, offsets = _skeleton(path, d)
    num = len(names)

    rot = _array(path, d, "rotation", 3)
    if rot.shape[0] == 0:
        raise MotionFileError(path, "motion has zero frames")
    if rot.shape[0] > MAX_FRAMES:
        raise MotionFileError(path, f"motion has {rot.shape[0]} frames; more than {MAX_FRAMES} "
                              "is refused")
    if rot.shape[1:] != (num, 4):
        raise MotionFileError(
            path, f"rotation has shape {rot.shape}, expected (T, {num}, 4) for {num} bodies"
        )
    frames = rot.shape[0]
    root = _array(path, d, "root_translation", 2)
    if root.shape != (frames, 3):
        raise MotionFileError(
            path, f"root_translation has shape {root.shape}, expected ({frames}, 3)"
        )
    with np.errstate(over="ignore"):  # a huge component: an inf norm, refused as not unit
        norms = np.linalg.norm(rot, axis=-1)
    weak = ~(norms >= MIN_NORM)  # zero or denormal: no direction to normalise to
    if weak.any():
        f, j = (int(i) for i in np.argwhere(weak)[0])
        raise MotionFileError(
            path, f"rotation quaternions are not unit length: frame {f} body {names[j]!r} is "
            f"zero-norm or denormal (norm {norms[f, j]:.3g} < {MIN_NORM:g})")
    worst = float(np.max(np.abs(norms - 1.0)))
    if worst > _QUAT_NORM_TOL:
        raise MotionFileError(
            path, f"rotation quaternions are not unit length (max |norm - 1| = {worst:.3g})"
        )

    if "is_local" not in d:
        raise MotionFileError(path, "missing key 'is_local'")
    is_local = d["is_local"]
    if not isinstance(is_local, (bool, np.bool_)):
        raise MotionFileError(path, f"'is_local' must be a bool, got {is_local!r}")
    with file_errors(path):
        quat = quat_normalize(_xyzw_to_wxyz(rot))
        if not is_local:
            quat = global_to_local(parents, quat)

    return PoselibClip(
        name=path.stem,
        fps=_fps(path, d),
        node_names=list(names),
        parents=parents,
        local_translation=offsets,
        local_rotation=quat,
        root_translation=root.astype(np.float64),
        source_is_local=bool(is_local),
    )
