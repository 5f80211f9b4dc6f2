"""Tests for the safe poselib SkeletonMotion loader."""

from __future__ import annotations

import builtins
import os
import pickle
import subprocess
import sys
from collections import OrderedDict
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from motionprior.motion.errors import MotionFileError
from motionprior.motion.poselib import load_poselib, read_poselib_dict
from motionprior.motion.quat import quat_mul, quat_normalize

DATA = Path(__file__).parents[1] / ".." / "shared" / "data"
S = np.sqrt(0.5)


def _wrap(a: np.ndarray) -> dict[str, Any]:
    return {"arr": a, "context": {"dtype": str(a.dtype)}}


def _motion_dict(
    rot_xyzw: np.ndarray,
    root: np.ndarray,
    offsets: np.ndarray,
    parents: list[int],
    is_local: bool = True,
    fps: Any = 30,
) -> OrderedDict:
    """Mimic poselib's SkeletonMotion.to_dict() layout."""
    t, j = rot_xyzw.shape[:2]
    return OrderedDict(
        rotation=_wrap(np.asarray(rot_xyzw, dtype=np.float32)),
        root_translation=_wrap(np.asarray(root, dtype=np.float32)),
        global_velocity=_wrap(np.zeros((t, j, 3), np.float32)),
        global_angular_velocity=_wrap(np.zeros((t, j, 3), np.float32)),
        skeleton_tree=OrderedDict(
            node_names=[f"b{i}" for i in range(j)],
            parent_indices=_wrap(np.asarray(parents, dtype=np.int64)),
            local_translation=_wrap(np.asarray(offsets, dtype=np.float32)),
        ),
        is_local=is_local,
        fps=np.array(fps) if isinstance(fps, int) else fps,
        __name__="SkeletonMotion",
    )


def _chain_dict(**kw: Any) -> OrderedDict:
    """3-body chain: root -> b1 at +x, b1 -> b2 at +y; frame 0 rotated, frame 1 identity."""
    rot = np.zeros((2, 3, 4))
    rot[..., 3] = 1.0
    rot[0, 0] = [0, 0, S, S]  # root: +90 deg about z
    rot[0, 1] = [S, 0, 0, S]  # b1: +90 deg about x (local)
    root = np.array([[1.0, 2.0, 3.0], [0.0, 0.0, 0.0]])
    offsets = np.array([[0.0, 0.0, 0.9], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    return _motion_dict(rot, root, offsets, [-1, 0, 1], **kw)


def _save(tmp_path: Path, obj: Any, name: str = "clip.npy") -> Path:
    path = tmp_path / name
    np.save(path, obj, allow_pickle=True)
    return path


# --------------------------------------------------------------------------- security


class _Evil:
    def __init__(self, func: Any, arg: str) -> None:
        self.func, self.arg = func, arg

    def __reduce__(self) -> tuple[Any, tuple[str]]:
        return (self.func, (self.arg,))


def _globals_named(path: Path) -> set[str]:
    """Globals a plain unpickler would resolve; unknown ones get an inert stand-in, not run."""
    real = {"_reconstruct", "scalar", "ndarray", "dtype", "OrderedDict"}
    seen: set[str] = set()

    class Recorder(pickle.Unpickler):
        def find_class(self, module: str, name: str) -> Any:
            seen.add(f"{module}.{name}")
            return super().find_class(module, name) if name in real else (lambda *a: None)

    with path.open("rb") as f:
        np.lib.format.read_magic(f)
        np.lib.format.read_array_header_1_0(f)
        Recorder(f).load()
    return seen


@pytest.mark.parametrize(
    ("func", "where"),
    [(os.system, "top"), (os.system, "nested"), (builtins.exec, "nested"), (np.load, "top")],
)
def test_code_execution_payload_is_refused(tmp_path: Path, func: Any, where: str) -> None:
    marker = tmp_path / "pwned"
    arg = f"touch {marker}" if func is os.system else str(marker)
    if func is builtins.exec:
        arg = f"open({str(marker)!r}, 'w').close()"
    evil = _Evil(func, arg)
    if where == "top":
        path = _save(tmp_path, np.array(evil, dtype=object))
    else:
        d = _chain_dict()
        d["rotation"]["context"] = evil  # buried deep inside an otherwise valid file
        path = _save(tmp_path, d)
    # The file really does name the dangerous callable, so a plain unpickler would run it.
    assert f"{func.__module__}.{func.__name__}" in _globals_named(path)
    with pytest.raises(MotionFileError, match="disallowed global") as err:
        load_poselib(path)
    assert err.value.path == path
    assert str(err.value).startswith(f"{path}: ")
    assert not marker.exists()


def test_refuses_pickle_bytes_with_valid_header(tmp_path: Path) -> None:
    # Hand-assembled: a genuine .npy v1.0 header followed by an arbitrary pickle.
    path = tmp_path / "hand.npy"
    with path.open("wb") as f:
        np.lib.format.write_array_header_1_0(
            f, {"descr": "|O", "fortran_order": False, "shape": ()}
        )
        # Protocol 2 rewrites the name to Python 2's commands.call; refused all the same.
        pickle.dump({"x": _Evil(subprocess.call, "true")}, f, protocol=2)
    with pytest.raises(MotionFileError, match=r"disallowed global \w+\.call"):
        read_poselib_dict(path)


def test_module_imports_no_torch_or_mujoco() -> None:
    code = (
        "import sys, motionprior.motion.poselib\n"
        "bad = [m for m in ('torch', 'mujoco') if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


# --------------------------------------------------------------------------- valid files


def test_synthetic_clip_fk_matches_hand_computation(tmp_path: Path) -> None:
    clip = load_poselib(_save(tmp_path, _chain_dict()))
    assert clip.name == "clip"
    assert clip.fps == 30.0 and clip.num_frames == 2 and clip.num_bodies == 3
    assert clip.node_names == ["b0", "b1", "b2"]
    np.testing.assert_array_equal(clip.parents, [-1, 0, 1])
    # xyzw -> wxyz
    np.testing.assert_allclose(clip.local_rotation[0, 0], [S, 0, 0, S], atol=1e-7)
    pos, quat = clip.global_transforms()
    # Frame 0: Rz90 maps +x to +y, so b1 = root + (0, 1, 0); b2's +y offset goes through
    # Rz90 * Rx90: Rx90 takes +y to +z, Rz90 leaves +z alone -> b2 = b1 + (0, 0, 1).
    # The root's own local_translation (0, 0, 0.9) is ignored, as in poselib.
    np.testing.assert_allclose(pos[0], [[1, 2, 3], [1, 3, 3], [1, 3, 4]], atol=1e-6)
    np.testing.assert_allclose(pos[1], [[0, 0, 0], [1, 0, 0], [1, 1, 0]], atol=1e-6)
    np.testing.assert_allclose(quat[0, 2], [0.5, 0.5, 0.5, 0.5], atol=1e-6)  # Rz90 * Rx90
    np.testing.assert_allclose(quat[1], np.tile([1.0, 0, 0, 0], (3, 1)))


@pytest.mark.parametrize("fps", [30, 30.0, np.float64(30.0), np.array(30, np.int32)])
def test_fps_forms(tmp_path: Path, fps: Any) -> None:
    d = _chain_dict()
    d["fps"] = fps  # numpy scalars exercise the pickled `scalar` global
    assert load_poselib(_save(tmp_path, d)).fps == 30.0


def test_global_rotations_converted_to_local(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    t, parents = 7, [-1, 0, 1, 1, 0, 4]
    local = quat_normalize(rng.normal(size=(t, len(parents), 4)))  # wxyz
    glob = local.copy()
    for j in range(1, len(parents)):
        glob[:, j] = quat_mul(glob[:, parents[j]], local[:, j])
    root = rng.normal(size=(t, 3))
    offsets = rng.normal(size=(len(parents), 3))
    to_xyzw = [1, 2, 3, 0]
    clip_l = load_poselib(
        _save(tmp_path, _motion_dict(local[..., to_xyzw], root, offsets, parents), "l.npy")
    )
    clip_g = load_poselib(
        _save(
            tmp_path,
            _motion_dict(glob[..., to_xyzw], root, offsets, parents, is_local=False),
            "g.npy",
        )
    )
    assert clip_l.source_is_local and not clip_g.source_is_local
    # q and -q are the same rotation; compare up to sign (float32 storage -> loose tolerance).
    dots = np.abs(np.sum(clip_g.local_rotation * local, axis=-1))
    np.testing.assert_allclose(dots, 1.0, atol=1e-6)
    pos_l, rot_l = clip_l.global_transforms()
    pos_g, rot_g = clip_g.global_transforms()
    np.testing.assert_allclose(pos_g, pos_l, atol=1e-5)
    np.testing.assert_allclose(np.abs(np.sum(rot_g * glob, -1)), 1.0, atol=1e-6)


# --------------------------------------------------------------------------- malformed files


def test_truncated_files(tmp_path: Path) -> None:
    good = _save(tmp_path, _chain_dict())
    data = good.read_bytes()
    for cut, problem in [(6, "not a valid .npy"), (len(data) // 2, "corrupt pickle")]:
        bad = tmp_path / f"cut{cut}.npy"
        bad.write_bytes(data[:cut])
        with pytest.raises(MotionFileError, match=problem):
            load_poselib(bad)


def test_not_an_object_array_and_missing_file(tmp_path: Path) -> None:
    with pytest.raises(MotionFileError, match="0-d object array"):
        load_poselib(_save(tmp_path, np.zeros((3, 4))))
    with pytest.raises(MotionFileError, match="cannot read"):
        load_poselib(tmp_path / "nope.npy")
    listed = np.empty((), dtype=object)
    listed[()] = [1, 2]
    with pytest.raises(MotionFileError, match="payload is list"):
        load_poselib(_save(tmp_path, listed))


def _set(d: OrderedDict, keys: tuple[str, ...], value: Any) -> None:
    for k in keys[:-1]:
        d = d[k]
    if value is _DELETE:
        del d[keys[-1]]
    else:
        d[keys[-1]] = value


_DELETE = object()
_F = np.float32


@pytest.mark.parametrize(
    ("keys", "value", "problem"),
    [
        (("rotation",), _DELETE, "missing key 'rotation'"),
        (("is_local",), _DELETE, "missing key 'is_local'"),
        (("fps",), _DELETE, "missing key 'fps'"),
        (("skeleton_tree",), _DELETE, "skeleton_tree"),
        (("rotation", "arr"), np.zeros((2, 3, 3), _F), r"rotation has shape \(2, 3, 3\)"),
        (("rotation", "arr"), np.zeros((0, 3, 4), _F), "zero frames"),
        (("rotation", "arr"), np.zeros((2, 3, 4), _F), "not unit length"),
        (("rotation", "arr"), np.full((2, 3, 4), np.nan, _F), "NaN or inf"),
        (("root_translation", "arr"), np.zeros((1, 3), _F), "root_translation has shape"),
        (("root_translation", "arr"), np.array([[0, 0, np.inf]] * 2, _F), "NaN or inf"),
        (("skeleton_tree", "parent_indices", "arr"), np.array([-1, 0]), "parent_indices"),
        (("skeleton_tree", "parent_indices", "arr"), np.array([-1, 2, 0]), "not a tree"),
        (("skeleton_tree", "parent_indices", "arr"), np.array([0, 0, 1]), "not a tree"),
        (("skeleton_tree", "local_translation", "arr"), np.zeros((3, 2), _F), "local_trans"),
        (("skeleton_tree", "node_names"), ["a", "a", "b"], "duplicates"),
        (("fps",), 0, "fps must be positive"),
        (("fps",), -30.0, "fps must be positive"),
        (("fps",), "30", "not a number"),
        (("is_local",), "yes", "must be a bool"),
        (("__name__",), "SkeletonState", "expected a SkeletonMotion"),
    ],
)
def test_malformed_content(tmp_path: Path, keys: tuple[str, ...], value: Any, problem: str) -> None:
    d = _chain_dict()
    _set(d, keys, value)
    path = _save(tmp_path, d)
    with pytest.raises(MotionFileError, match=problem) as err:
        load_poselib(path)
    assert str(err.value).startswith(f"{path}: ")


def test_error_pickles_round_trip() -> None:
    err = pickle.loads(pickle.dumps(MotionFileError("a/b.npy", "broken")))
    assert str(err) == "a/b.npy: broken" and err.problem == "broken"


# --------------------------------------------------------------------------- real files

REAL = [
    ("isaacgymenvs/amp_humanoid_walk.npy", 154, 15, 60.0, True),
    ("isaacgymenvs/amp_humanoid_run.npy", 82, 15, 60.0, True),
    ("isaacgymenvs/amp_humanoid_dance.npy", 902, 15, 60.0, True),
    ("protomotions/amp_humanoid_walk.npy", 40, 15, 30.0, True),
    ("protomotions/smpl_humanoid_walk.npy", 511, 24, 100.0, False),
]


def _gaussian_smooth(x: np.ndarray, sigma: float = 2.0) -> np.ndarray:
    radius = int(4 * sigma + 0.5)
    k = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma) ** 2)
    k /= k.sum()
    pad = np.concatenate([x[radius - 1 :: -1], x, x[: -radius - 1 : -1]], axis=0)
    return sum(w * pad[i : i + len(x)] for i, w in enumerate(k))


@pytest.mark.parametrize(("rel", "frames", "bodies", "fps", "is_local"), REAL)
def test_real_files(rel: str, frames: int, bodies: int, fps: float, is_local: bool) -> None:
    if not DATA.is_dir():
        pytest.skip("../shared/data absent")
    clip = load_poselib(DATA / rel)
    assert (clip.num_frames, clip.num_bodies, clip.fps) == (frames, bodies, fps)
    assert clip.source_is_local == is_local
    assert clip.node_names[0].lower() == "pelvis"
    np.testing.assert_allclose(np.linalg.norm(clip.local_rotation, axis=-1), 1.0, atol=1e-12)
    # poselib stored global_velocity = gaussian(sigma=2)-smoothed gradient of ITS forward
    # kinematics; matching it away from the ends checks our FK and global->local conversion.
    pos, _ = clip.global_transforms()
    stored = read_poselib_dict(DATA / rel)["global_velocity"]["arr"]
    ours = _gaussian_smooth(np.gradient(pos, axis=0) * clip.fps)
    np.testing.assert_allclose(ours[10:-10], stored[10:-10], atol=1e-4)
