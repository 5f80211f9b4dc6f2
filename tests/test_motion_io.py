"""Finding and loading clips (built-in names, extensions) and the versioned .npz format."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from motionprior.motion import io as mio
from motionprior.motion import npz
from motionprior.motion.errors import MotionFileError
from motionprior.motion.io import builtin_clips, list_clips, load_motion, resolve_motion
from motionprior.motion.npz import load_npz, save_npz

BUILTINS = {"backflip", "cartwheel", "crawl", "dance_a", "dance_b", "getup_facedown",
            "getup_faceup", "jump", "kick", "punch", "roll", "run", "spin", "spinkick", "walk"}
PACKAGED = {"walk", "run", "spinkick", "backflip"}


def _arrays(m) -> tuple:
    return (m.root_pos, m.root_quat, m.joint_pos)


def test_builtin_clips_are_the_package_clips_plus_pybullets() -> None:
    clips = builtin_clips()
    assert set(clips) == (BUILTINS if mio.pybullet_clips() else PACKAGED)
    assert all(p.is_file() and p.name == f"humanoid3d_{n}.txt" for n, p in clips.items())
    for name in PACKAGED:  # the package's own copy wins
        assert clips[name].parent == mio.PACKAGE_CLIPS
    assert (mio.PACKAGE_CLIPS / "LICENSE").read_text().count("MIT License") == 1


def test_packaged_clips_equal_pybullets_copies() -> None:
    theirs = mio.pybullet_clips()
    if not theirs:
        pytest.skip("pybullet_data not installed (the optional clips extra)")
    for name in PACKAGED:
        assert (mio.PACKAGE_CLIPS / f"humanoid3d_{name}.txt").read_bytes() == \
            theirs[name].read_bytes()


def test_builtin_clips_without_pybullet(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "pybullet_data", None)  # import now raises ImportError
    assert set(builtin_clips()) == PACKAGED
    assert resolve_motion("walk") == mio.PACKAGE_CLIPS / "humanoid3d_walk.txt"
    assert load_motion("run").num_frames > 2
    with pytest.raises(MotionFileError, match=r"motionprior\[clips\]") as err:
        resolve_motion("cartwheel")
    assert str(err.value).startswith("cartwheel: not a file or built-in clip")


def test_demo_clips_and_training_work_without_pybullet(tmp_path: Path) -> None:
    # a child interpreter in which pybullet_data cannot be imported
    hide = ("import sys; sys.modules['pybullet_data'] = None; "
            "from motionprior.cli.main import main; sys.exit(main(sys.argv[1:]))")
    run = [sys.executable, "-c", hide]
    p = subprocess.run(run + ["motion", "list"], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "walk" in p.stdout and "cartwheel" not in p.stdout
    p = subprocess.run(run + ["train", "--preset", "walk", "--out", str(tmp_path / "r"),
                              "--max-samples", "512", "--env.num-envs", "32",
                              "--num-steps", "16", "--eval-every", "0", "--no-progress",
                              "--env.nthread", "1", "--disc.batch-size", "64"],
                       capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "r" / "policy.pt").is_file()


def test_resolve_prefers_files_then_builtins(tmp_path: Path, monkeypatch) -> None:
    assert resolve_motion("walk") == builtin_clips()["walk"]
    assert resolve_motion("humanoid3d_run") == builtin_clips()["run"]
    local = tmp_path / "walk"
    local.write_text("{}")
    monkeypatch.chdir(tmp_path)
    assert resolve_motion("walk") == Path("walk")  # a file of that name wins


def test_resolve_unknown_name() -> None:
    with pytest.raises(MotionFileError) as err:
        resolve_motion("no_such_clip")
    plain = "no_such_clip: not a file or built-in clip (see motionprior motion list)"
    if mio.pybullet_clips():
        assert str(err.value) == plain
    else:  # without the optional clips, the line says where more come from
        assert str(err.value) == f"{plain}; {mio.NO_PYBULLET}"


def test_resolve_folder_is_not_a_file(tmp_path: Path) -> None:
    with pytest.raises(MotionFileError, match="is not a file"):
        resolve_motion(tmp_path)


def test_load_motion_unknown_extension(tmp_path: Path) -> None:
    path = tmp_path / "clip.bvh"
    path.write_text("HIERARCHY")
    with pytest.raises(MotionFileError, match=r"unknown extension '\.bvh'"):
        load_motion(path)


def test_load_builtin_walk() -> None:
    m = load_motion("walk")
    assert m.name == "walk" and m.loop and m.num_frames == 39
    assert m.fps == pytest.approx(30.0, rel=1e-3)


def test_npz_round_trip_is_exact(tmp_path: Path) -> None:
    m = load_motion("spinkick").with_frames(fixes=("dedup", "ground-clip"))
    out = save_npz(m, tmp_path / "spinkick.npz")
    back = load_npz(out)
    for a, b in zip(_arrays(m), _arrays(back), strict=True):
        np.testing.assert_array_equal(a, b)
    assert (back.name, back.source, back.fps, back.loop, back.fixes) == (
        m.name, m.source, m.fps, m.loop, m.fixes)
    assert [p.name for p in tmp_path.iterdir()] == ["spinkick.npz"]  # no temp left behind
    with np.load(out, allow_pickle=False) as z:
        assert set(z.files) == set(npz.KEYS)
        assert z["format"].item() == "motionprior-motion" and z["version"].item() == 1
        assert json.loads(z["fixes"].item()) == ["dedup", "ground-clip"]


def test_failed_save_keeps_old_file_and_leaves_no_temp(tmp_path: Path, monkeypatch) -> None:
    out = tmp_path / "walk.npz"
    save_npz(load_motion("walk"), out)
    before = out.read_bytes()

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(npz.np, "savez", boom)
    with pytest.raises(OSError, match="disk full"):
        save_npz(load_motion("run"), out)
    assert out.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["walk.npz"]


def _write_npz(path: Path, **changes) -> Path:
    """A valid walk .npz with some keys replaced (None: removed)."""
    m = load_motion("walk")
    data = {"format": np.array("motionprior-motion"), "version": np.array(1),
            "name": np.array(m.name), "source": np.array(m.source), "fps": np.array(m.fps),
            "loop": np.array(True), "root_pos": m.root_pos, "root_quat": m.root_quat,
            "joint_pos": m.joint_pos, "fixes": np.array("[]")}
    data.update(changes)
    np.savez(path, **{k: v for k, v in data.items() if v is not None})
    return path


@pytest.mark.parametrize(("changes", "problem"), [
    ({"version": np.array(2)}, "format version 2 is not supported"),
    ({"format": np.array("other")}, "format is 'other'"),
    ({"joint_pos": None}, "missing keys ['joint_pos']"),
    ({"extra": np.zeros(3)}, "unexpected keys ['extra']"),
    ({"joint_pos": np.zeros((39, 27))}, "'joint_pos' must be float (T, 28)"),
    ({"root_pos": np.zeros((38, 3))}, "frame counts differ"),
    ({"root_pos": np.full((39, 3), np.nan)}, "NaN or inf in 'root_pos' frame 0"),
    ({"fps": np.array(-30.0)}, "fps must be positive"),
    ({"loop": np.array("yes")}, "'loop' must be a scalar"),
    ({"root_quat": np.zeros((39, 4))}, "not a unit quaternion"),
    ({"fixes": np.array("[1]")}, "'fixes' must be a JSON list of strings"),
    ({"fixes": np.array("[")}, "'fixes' is not valid JSON"),
    ({"root_pos": np.zeros((1, 3)), "root_quat": np.array([[1.0, 0, 0, 0]]),
      "joint_pos": np.zeros((1, 28))}, "at least 2 are needed"),
])
def test_load_npz_validates(tmp_path: Path, changes: dict, problem: str) -> None:
    path = _write_npz(tmp_path / "bad.npz", **changes)
    with pytest.raises(MotionFileError) as err:
        load_npz(path)
    assert str(err.value).startswith(f"{path}: ")
    assert problem in err.value.problem


def test_load_npz_refuses_pickled_arrays(tmp_path: Path) -> None:
    marker = tmp_path / "ran"
    path = _write_npz(tmp_path / "evil.npz",
                      name=np.array([_Evil(f"touch {marker}")], dtype=object))
    with pytest.raises(MotionFileError, match="refusing to load"):
        load_npz(path)
    assert not marker.exists()


class _Evil:
    def __init__(self, cmd: str) -> None:
        self.cmd = cmd

    def __reduce__(self) -> tuple:
        return (os.system, (self.cmd,))  # what a plain np.load(allow_pickle=True) would run


@pytest.mark.parametrize("content", [b"", b"not a zip", b"PK\x03\x04truncated"])
def test_load_npz_garbage(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "junk.npz"
    path.write_bytes(content)
    with pytest.raises(MotionFileError) as err:
        load_npz(path)
    assert err.value.path == path


def test_list_builtins() -> None:
    entries = {e.name: e for e in list_clips()}
    assert set(entries) == (BUILTINS if mio.pybullet_clips() else PACKAGED)
    walk = entries["walk"]
    assert walk.error is None and walk.frames == 39 and walk.loop
    assert walk.duration == pytest.approx(38 / walk.fps)


def test_list_folder_reports_unloadable_files(tmp_path: Path) -> None:
    save_npz(load_motion("walk"), tmp_path / "a.npz")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "LICENSE.txt").write_text("MIT License")
    (tmp_path / "notes.md").write_text("ignored: not a clip extension")
    entries = list_clips(tmp_path)
    assert [e.name for e in entries] == ["a", "sub/LICENSE"]
    assert entries[0].frames == 39 and entries[0].error is None
    assert "invalid JSON" in entries[1].error
    with pytest.raises(MotionFileError, match="not a folder"):
        list_clips(tmp_path / "missing")


def test_motion_modules_do_not_import_simulator() -> None:
    code = ("import sys\nimport motionprior.motion.io, motionprior.motion.npz, "
            "motionprior.motion.health, motionprior.motion.amp_humanoid\n"
            "from motionprior.motion.io import load_motion\nload_motion('walk')\n"
            "bad = [m for m in sys.modules if m == 'mujoco' or m.startswith('motionprior.sim')"
            " or m == 'pybullet']\nassert not bad, bad\n")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_shared_deepmimic_clips_load(shared_data: Path) -> None:
    for path in sorted((shared_data / "deepmimic" / "motions").glob("*.txt")):
        m = load_motion(path)
        assert m.num_frames >= 2 and m.duration > 0, path
    assert mio.resolve_motion(shared_data / "deepmimic" / "motions" / "humanoid3d_walk.txt")


def test_custom_dataset_manifest_builds(shared_data) -> None:
    from motionprior.train.data import build_library

    root = Path(__file__).resolve().parents[1]
    lib = build_library(str(root / "configs" / "datasets" / "walk_plus_long_walks.yaml"))
    assert [m.name for m in lib.motions] == ["walk", "humanoid3d_long_walk3",
                                             "humanoid3d_walk_to_ready_mirror"]
    assert abs(float(lib.weights.sum()) - 1.0) < 1e-9 and float(lib.weights[2]) == 0.2
