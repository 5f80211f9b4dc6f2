"""Hostile input: every loader, every class of bad file, a one-line error naming the file.

For each loader (DeepMimic .txt, poselib .npy, our .npz, YAML motion manifests, checkpoints,
training configs) a valid file is built in tmp_path, broken in one way, and loaded: the loader
must raise InputFileError whose text is one line, starts with the path and names the problem.
A representative subset goes through the `motionprior` CLI: exit status 2, one stderr line
`error: PATH: problem`, no traceback, nothing written. Bounds are those of motion.validate.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hostile_cases import (
    CASES,
    CONFIG,
    LOADERS,
    MANIFEST,
    _check_ckpt,
)
from hostile_writers import (
    WALK,
    _ckpt,
    _dm,
    _frame,
    _npy,
    _npz,
    _text,
    _walk_arrays,
)

from motionprior.datasets.build import build_manifest
from motionprior.errors import InputFileError
from motionprior.motion import quat as Q
from motionprior.motion import validate
from motionprior.motion.amp_humanoid import poselib_to_motion
from motionprior.motion.deepmimic import load_deepmimic
from motionprior.motion.errors import MotionFileError
from motionprior.motion.motion import Motion
from motionprior.motion.npz import load_npz
from motionprior.motion.poselib import load_poselib
from motionprior.train.config import TrainConfig, read_config

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _assert_one_line(err: BaseException, path: Path, words: str) -> None:
    msg = str(err)
    assert isinstance(err, InputFileError), type(err)
    assert "\n" not in msg and "\r" not in msg
    assert msg.startswith(f"{path}"), msg
    assert words in msg, msg


@pytest.mark.parametrize(("loader", "case"), sorted(CASES), ids=lambda x: x)
def test_loader_refuses(loader: str, case: str, tmp_path: Path) -> None:
    writer, words = CASES[(loader, case)]
    path = writer(tmp_path)
    with pytest.raises(InputFileError) as err:
        LOADERS[loader](path)
    _assert_one_line(err.value, path, words)
    assert not (tmp_path / "pwned").exists()  # the malicious pickles ran nothing


GARBAGE = ("empty", "truncated", "random_bytes", "png")
REQUIRED = {  # the classes of bad input each loader must keep covering
    "deepmimic": ("nan", "inf", "far_root", "absurd_angle", "teleport", "joint_spike",
                  "zero_duration", "absurd_duration", "tiny_duration", "zero_root_quat",
                  "denormal_quat", "loop_number", "string_number", "frames_mapping"),
    "poselib": ("nan_rotation", "inf_root", "far_root", "teleport", "root_spin", "zero_quat",
                "denormal_quat", "fps_zero", "fps_nan", "fps_absurd", "fps_string", "tree_list",
                "24_bodies", "renamed_body", "code_execution"),
    "npz": ("nan", "inf", "far_root", "absurd_angle", "teleport", "joint_spike", "root_spin",
            "fps_zero", "fps_nan", "fps_absurd", "fps_slow", "zero_quat", "denormal_quat",
            "fps_string", "string_frames", "pickled_object"),
    "manifest": ("weight_misspelt", "top_key_misspelt", "file_number", "weight_bool",
                 "weight_nan", "weight_negative", "list", "clips_mapping", "old_format",
                 "file_missing"),
    "checkpoint": ("not_dict", "wrong_shape", "code_execution", "nan_weights", "missing_key",
                   "wrong_format", "samples_bool"),
    "config": ("renamed_key", "renamed_nested_key", "string_number", "list_mapping", "nan"),
}


def test_every_loader_meets_every_class() -> None:
    assert set(REQUIRED) == set(LOADERS)
    for loader, cases in REQUIRED.items():
        missing = [c for c in GARBAGE + cases if (loader, c) not in CASES]
        assert not missing, (loader, missing)


def test_the_valid_bases_load(tmp_path: Path) -> None:
    """Each broken file differs from a valid one in one way: the valid ones load."""
    assert load_deepmimic(_dm(lambda d: None)(tmp_path)).num_frames == 39
    m = poselib_to_motion(load_poselib(_npy(lambda d: None)(tmp_path)), tmp_path / "clip.npy")
    assert m.num_frames == 10 and m.fps == 30.0
    np.testing.assert_array_equal(load_npz(_npz()(tmp_path)).joint_pos, WALK.joint_pos)
    data = build_manifest(_text("m.yaml", MANIFEST)(tmp_path))
    assert [m.name for m in data.motions] == ["walk", "run"] and data.weights == (1.0, 0.5)
    assert read_config(_text("c.yaml", CONFIG)(tmp_path)) == TrainConfig()
    _check_ckpt(_ckpt()(tmp_path))


def test_real_clip_data_within_bounds() -> None:
    """The bounds leave margin on real data: the walk's rates are far inside them."""
    assert np.abs(WALK.joint_vel).max() < validate.MAX_ANGULAR_RATE_RADPS / 100
    assert np.linalg.norm(WALK.root_lin_vel, axis=1).max() < validate.MAX_ROOT_SPEED_MPS / 100


def test_resampling_cannot_allocate_beyond_the_frame_cap(tmp_path: Path, monkeypatch) -> None:
    # One 1 s frame among 33 ms ones: resampling at the median would add 30 frames.
    import motionprior.motion.deepmimic as dm

    monkeypatch.setattr(dm, "MAX_FRAMES", 50)
    path = _dm(_frame(4, 0, 1.0))(tmp_path)
    with pytest.raises(MotionFileError) as err:
        load_deepmimic(path)
    _assert_one_line(err.value, path, "would give 68 frames; more than 50 is refused")


def test_npz_zip_bomb_is_refused_before_reading(tmp_path: Path, monkeypatch) -> None:
    import motionprior.motion.npz as npz

    monkeypatch.setattr(npz, "MAX_MEMBER_BYTES", 10_000)
    data = _walk_arrays()
    data["joint_pos"] = np.zeros((100, 28))  # 22 kB of zeros compress to a few hundred bytes
    np.savez_compressed(tmp_path / "bomb.npz", **data)
    with pytest.raises(MotionFileError) as err:
        load_npz(tmp_path / "bomb.npz")
    _assert_one_line(err.value, tmp_path / "bomb.npz", "'joint_pos.npy' inflates to 22528 bytes")


def test_npz_header_claiming_more_than_it_holds(tmp_path: Path) -> None:
    path = _npz()(tmp_path)
    blob = path.read_bytes()
    head = b"'shape': (39, 28)"
    assert blob.count(head) == 1
    path.write_bytes(blob.replace(head, b"'shape': (99, 28)"))  # same length, 2.5x the data
    with pytest.raises(MotionFileError) as err:
        load_npz(path)
    _assert_one_line(err.value, path, "'joint_pos.npy' claims shape (99, 28)")


# --------------------------------------------------------------------------- fuzz


HOSTILE_VALUES = [None, "x", True, [], {}, 1e308, -1e308, 1e300, -0.0, 0, 10**30, 10**400,
                  float("nan"), float("inf"), 1e-320, -5, 2.5e3]


def test_deepmimic_value_fuzz(tmp_path: Path) -> None:
    """Any single hostile value anywhere in a frame: a Motion or a MotionFileError, nothing
    else (no ValueError, TypeError, IndexError, ZeroDivisionError, RuntimeWarning NaN)."""
    rng = np.random.default_rng(1)
    refused = 0
    for k in range(60):
        i, j = int(rng.integers(39)), int(rng.integers(44))
        value = HOSTILE_VALUES[k % len(HOSTILE_VALUES)]
        path = _dm(_frame(i, j, value))(tmp_path)
        try:
            m = load_deepmimic(path)
        except MotionFileError as e:
            _assert_one_line(e, path, "")
            refused += 1
            continue
        assert np.all(np.isfinite(m.joint_pos)) and np.all(np.isfinite(m.root_quat))
    assert refused >= 30  # most of these values are refused, not silently converted


@pytest.mark.parametrize("fmt", ["deepmimic", "poselib", "npz", "checkpoint"])
def test_truncation_and_byte_flip_fuzz(fmt: str, tmp_path: Path) -> None:
    writer = {"deepmimic": _dm(lambda d: None), "poselib": _npy(lambda d: None),
              "npz": _npz(), "checkpoint": _ckpt()}[fmt]
    path = writer(tmp_path)
    good = path.read_bytes()
    rng = np.random.default_rng(2)
    for cut in np.linspace(1, len(good) - 1, 12).astype(int):
        path.write_bytes(good[:cut])
        with pytest.raises(InputFileError) as err:
            LOADERS[fmt](path)
        _assert_one_line(err.value, path, "")
    for _ in range(25):  # a flipped byte: loads (it hit a value) or one clean error
        bad = bytearray(good)
        bad[int(rng.integers(len(bad)))] ^= 0xFF
        path.write_bytes(bytes(bad))
        try:
            LOADERS[fmt](path)
        except InputFileError as e:
            _assert_one_line(e, path, "")


# --------------------------------------------------------------------------- helpers


def test_file_errors_backstop_names_the_file() -> None:
    for exc in (ValueError("bad"), TypeError("t"), KeyError("k"), IndexError("i"),
                ZeroDivisionError("z")):
        with pytest.raises(MotionFileError) as err, validate.file_errors("a/clip.txt"):
            raise exc
        assert str(err.value).startswith("a/clip.txt: cannot convert the clip (")
        assert type(exc).__name__ in str(err.value)
    inner = MotionFileError("b.txt", "own message")
    with pytest.raises(MotionFileError) as err, validate.file_errors("a/clip.txt"):
        raise inner
    assert err.value is inner


@pytest.mark.parametrize("q", [[0.0, 0, 0, 0], [1e-9, 0, 0, 0], [np.nan, 0, 0, 1],
                               [np.inf, 0, 0, 0], [1e200, 1e200, 0, 0]])
def test_quat_normalize_refuses_degenerate(q: list[float]) -> None:
    with pytest.raises(Q.QuaternionError, match="zero, denormal"):
        Q.quat_normalize(np.array([[1.0, 0, 0, 0], q]))
    with pytest.raises(Q.QuaternionError, match=r"at index \[1\]"):
        Q.quat_to_rotvec(np.array([[1.0, 0, 0, 0], q]))
    np.testing.assert_allclose(Q.quat_normalize([0.0, 0, 0, 2e-6]), [0, 0, 0, 1])


def test_motion_post_init_refuses_zero_root_quat() -> None:
    with pytest.raises(ValueError, match="zero-norm or denormal root quaternion"):
        Motion("m", "x", 30.0, False, np.zeros((2, 3)), np.zeros((2, 4)), np.zeros((2, 28)))


