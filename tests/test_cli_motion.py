"""`motionprior motion list|info|convert` and `motionprior pose-error`, good and bad input."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections import OrderedDict
from pathlib import Path

import numpy as np
import pytest

from motionprior.cli.main import main
from motionprior.motion.bvh import format_bvh
from motionprior.motion.bvh_humanoid28 import to_bvh
from motionprior.motion.io import builtin_clips, load_motion
from motionprior.motion.npz import load_npz, save_npz


def _walk_json() -> dict:
    return json.loads(builtin_clips()["walk"].read_text())


def _write_json(path: Path, data: dict) -> Path:
    path.write_text(json.dumps(data))
    return path


def _poselib_24(path: Path) -> Path:
    """A well-formed poselib SkeletonMotion of a 24-body (SMPL-like) skeleton."""
    t, j = 4, 24

    def wrap(a):
        return {"arr": a, "context": {"dtype": str(a.dtype)}}

    rot = np.tile(np.array([0, 0, 0, 1], np.float32), (t, j, 1))
    d = OrderedDict(
        rotation=wrap(rot), root_translation=wrap(np.zeros((t, 3), np.float32)),
        skeleton_tree=OrderedDict(node_names=[f"J{i}" for i in range(j)],
                                  parent_indices=wrap(np.arange(-1, j - 1, dtype=np.int64)),
                                  local_translation=wrap(np.ones((j, 3), np.float32))),
        is_local=True, fps=np.array(30), __name__="SkeletonMotion")
    np.save(path, np.array(d, dtype=object), allow_pickle=True)
    return path


class _RunsCode:
    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple:
        return (os.system, (f"touch {self.marker}",))


def _bad_cases() -> dict:
    """case -> (writer(tmp_path) -> path, expected problem substring)."""

    def truncated(tmp):
        p = tmp / "truncated.txt"
        p.write_text(builtin_clips()["walk"].read_text()[:500])
        return p

    def invalid(tmp):
        p = tmp / "invalid.txt"
        p.write_text('{"Loop": "wrap", "Frames": [[0.03, 1, 2,, 3]]}')
        return p

    def columns(tmp):
        d = _walk_json()
        d["Frames"][3] = d["Frames"][3][:-2]
        return _write_json(tmp / "columns.txt", d)

    def nan(tmp):
        d = _walk_json()
        d["Frames"][5][2] = float("nan")
        return _write_json(tmp / "nan.txt", d)  # json writes the NaN literal Python accepts

    def inf(tmp):
        d = _walk_json()
        d["Frames"][6][9] = float("inf")
        return _write_json(tmp / "inf.txt", d)

    def zero_duration(tmp):
        d = _walk_json()
        d["Frames"][4][0] = 0.0
        return _write_json(tmp / "zero.txt", d)

    def negative_duration(tmp):
        d = _walk_json()
        d["Frames"][4][0] = -0.03
        return _write_json(tmp / "negative.txt", d)

    def empty(tmp):
        return _write_json(tmp / "empty.txt", {"Loop": "wrap", "Frames": []})

    def bodies_24(tmp):
        return _poselib_24(tmp / "smpl_like.npy")

    def pickle_code(tmp):
        p = tmp / "evil.npy"
        np.save(p, np.array(_RunsCode(tmp / "pwned"), dtype=object), allow_pickle=True)
        return p

    def extension(tmp):
        p = tmp / "clip.fbx"
        p.write_bytes(b"Kaydara FBX Binary")
        return p

    def missing(tmp):
        return tmp / "missing.txt"

    def npz_version(tmp):
        p = tmp / "future.npz"
        save_npz(load_motion("walk"), p)
        with np.load(p) as z:
            data = dict(z)
        data["version"] = np.array(2)
        np.savez(p, **data)
        return p

    return {
        "truncated_json": (truncated, "invalid JSON"),
        "invalid_json": (invalid, "invalid JSON"),
        "wrong_columns": (columns, "frame 3 has 42 columns, expected 44"),
        "nan": (nan, "NaN or inf in frame 5"),
        "inf": (inf, "NaN or inf in frame 6"),
        "zero_duration": (zero_duration, "frame 4 has non-positive duration"),
        "negative_duration": (negative_duration, "frame 4 has non-positive duration"),
        "empty_clip": (empty, "empty clip"),
        "wrong_body_count": (bodies_24, "skeleton has 24 bodies"),
        "forbidden_pickle": (pickle_code, "refusing to unpickle disallowed global"),
        "unknown_extension": (extension, "unknown extension '.fbx'"),
        "missing_file": (missing, "not a file or built-in clip"),
        "npz_future_version": (npz_version, "format version 2 is not supported"),
    }


BAD = _bad_cases()


def _expect_one_error(capsys, rc: int, path: Path, problem: str) -> None:
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert rc == 2
    assert len(lines) == 1, err
    assert lines[0].startswith(f"error: {path}: "), lines[0]
    assert problem in lines[0]
    assert "Traceback" not in err


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_convert(case: str, tmp_path: Path, capsys) -> None:
    writer, problem = BAD[case]
    src = writer(tmp_path)
    out = tmp_path / "out.npz"
    rc = main(["motion", "convert", str(src), str(out), "--dedup", "--ground", "clip"])
    _expect_one_error(capsys, rc, src, problem)
    assert not out.exists()
    assert not (tmp_path / "pwned").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out.npz")]


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_info_and_pose_error(case: str, tmp_path: Path, capsys) -> None:
    writer, problem = BAD[case]
    src = writer(tmp_path)
    _expect_one_error(capsys, main(["motion", "info", str(src)]), src, problem)
    _expect_one_error(capsys, main(["pose-error", "walk", str(src)]), src, problem)


def test_real_smpl_file_is_refused(shared_data: Path, tmp_path: Path, capsys) -> None:
    src = shared_data / "protomotions" / "smpl_humanoid_walk.npy"
    rc = main(["motion", "convert", str(src), str(tmp_path / "o.npz")])
    _expect_one_error(capsys, rc, src, "skeleton has 24 bodies")
    assert not (tmp_path / "o.npz").exists()


def test_convert_output_checks_come_first(tmp_path: Path, capsys) -> None:
    out = tmp_path / "walk.txt"
    _expect_one_error(capsys, main(["motion", "convert", "walk", str(out)]), out,
                      "output must be a .npz file")
    out = tmp_path / "no" / "walk.npz"
    _expect_one_error(capsys, main(["motion", "convert", "walk", str(out)]), out,
                      "output folder does not exist")


def test_convert_fix_failure_is_one_line(tmp_path: Path, capsys) -> None:
    still = tmp_path / "still.txt"
    d = _walk_json()
    d["Frames"] = [d["Frames"][0]] * 5
    _write_json(still, d)
    out = tmp_path / "o.npz"
    rc = main(["motion", "convert", str(still), str(out), "--dedup"])
    _expect_one_error(capsys, rc, still, "--dedup:")
    assert not out.exists()


def test_cli_error_through_entry_point(tmp_path: Path) -> None:
    missing = tmp_path / "missing.txt"
    proc = subprocess.run([sys.executable, "-m", "motionprior.cli.main", "motion", "info",
                           str(missing)], capture_output=True, text=True)
    assert proc.returncode == 2
    (line,) = proc.stderr.splitlines()
    assert line.startswith(f"error: {missing}: not a file or built-in clip (see motionprior "
                           "motion list)")


# --------------------------------------------------------------------------- happy paths


def test_list_shows_walk(capsys) -> None:
    assert main(["motion", "list"]) == 0
    rows = {line.split()[0]: line.split() for line in capsys.readouterr().out.splitlines()[1:]}
    from motionprior.motion.io import pybullet_clips

    assert rows["walk"][1] == "39" and rows["walk"][-1] == "yes"
    # the 4 packaged clips, or all 15 DeepMimic clips with the optional pybullet wheel
    assert len(rows) == (15 if pybullet_clips() else 4)


def test_list_folder(tmp_path: Path, capsys) -> None:
    save_npz(load_motion("run"), tmp_path / "myrun.npz")
    (tmp_path / "README.txt").write_text("not a clip")
    assert main(["motion", "list", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[1].split()[:2] == ["myrun", "25"]
    assert "not loadable:" in out and "README: invalid JSON" in out


def test_info_builtin_walk(capsys) -> None:
    assert main(["motion", "info", "walk"]) == 0
    out = capsys.readouterr().out
    assert "39 frames at 30.0012 fps" in out and "looping" in out
    assert "mean root speed" in out and "health:" in out and "lowest foot point" in out
    assert main(["motion", "info", "walk", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["summary"]["frames"] == 39 and r["health"]["duplicates"]["count"] == 0
    assert r["summary"]["mean_root_speed_mps"] > 0.5
    assert "conversion_floor" not in r


def test_info_poselib_reports_floor(shared_data: Path, capsys) -> None:
    path = shared_data / "isaacgymenvs" / "amp_humanoid_walk.npy"
    assert main(["motion", "info", str(path), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["conversion_floor"]["max_m"] < 0.01
    assert r["health"]["duplicates"]["every_pose_twice"]
    assert any("stored twice" in f for f in r["findings"])


def test_convert_round_trip(tmp_path: Path, capsys) -> None:
    out = tmp_path / "walk.npz"
    assert main(["motion", "convert", "walk", str(out)]) == 0
    assert "fixes: none" in capsys.readouterr().out
    a, b = load_motion("walk"), load_npz(out)
    for x, y in ((a.root_pos, b.root_pos), (a.root_quat, b.root_quat),
                 (a.joint_pos, b.joint_pos)):
        np.testing.assert_array_equal(x, y)
    assert (b.fps, b.loop, b.fixes, b.name) == (a.fps, a.loop, (), "walk")
    assert load_motion(out).num_frames == 39  # .npz loads through load_motion too


def test_convert_records_fixes(tmp_path: Path, capsys) -> None:
    d = _walk_json()
    d["Loop"] = "none"
    d["Frames"] = [[1 / 60] + f[1:] for f in d["Frames"] for _ in range(2)]  # every pose twice
    d["Frames"][-1][0] = 0.0
    src = _write_json(tmp_path / "doubled.txt", d)
    out = tmp_path / "fixed.npz"
    rc = main(["motion", "convert", str(src), str(out), "--dedup", "--ground", "frame",
               "--clamp-limits", "--trim-loop"])
    assert rc == 0, capsys.readouterr().err
    m = load_npz(out)
    assert m.fixes == ("dedup", "clamp-limits", "trim-loop", "ground-frame")
    assert m.loop and m.num_frames <= 39 and m.fps == pytest.approx(30.0)  # 78 frames -> 39


def _yawed(walk, angle: float):
    """The clip turned by `angle` about the vertical through the origin."""
    from motionprior.motion import quat as Q

    q = Q.quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), np.array(angle))
    qs = np.broadcast_to(q, walk.root_quat.shape)
    return walk.with_frames(root_pos=Q.quat_rotate(qs, walk.root_pos),
                            root_quat=Q.quat_mul(qs, walk.root_quat))


def test_pose_error_self_half_a_cycle_late_and_yawed(tmp_path: Path, capsys) -> None:
    assert main(["pose-error", "walk", "walk", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["time_aligned_m"] == 0.0 and r["dtw_m"] < 2e-3
    assert r["frame"] == "heading frame" and r["ref_matched"].startswith("tiled")
    # the walk starting half a cycle later, as a non-looping clip: the phase costs nothing
    walk = load_motion("walk")
    idx = (np.arange(39) + 19) % 38
    late = walk.with_frames(root_pos=walk.root_pos[idx], root_quat=walk.root_quat[idx],
                            joint_pos=walk.joint_pos[idx], loop=False)
    path = save_npz(late, tmp_path / "late.npz")
    assert main(["pose-error", "walk", str(path), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["aligned_frames"] == 39 and r["time_aligned_m"] > 0.05
    assert r["dtw_m"] < 3e-3
    # a BVH clip loads as `motion info` loads it: humanoid28's own skeleton converts exactly
    bvh = tmp_path / "walk.bvh"
    bvh.write_text(format_bvh(to_bvh(walk.root_pos, walk.root_quat, walk.joint_pos, walk.fps)))
    assert main(["pose-error", str(bvh), str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["dtw_m"] < 3e-3
    # facing another way: nothing in the heading frame, the turn itself in world axes
    turned = save_npz(_yawed(walk, 1.2), tmp_path / "turned.npz")
    assert main(["pose-error", "walk", str(turned)]) == 0
    text = capsys.readouterr().out
    assert text.startswith("pose error (heading frame), phase-robust DTW: 0.00")
    assert "headings aligned" in text
    assert main(["pose-error", "walk", str(turned), "--world", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["frame"] == "world axes" and r["dtw_m"] > 0.1


def test_pose_error_resamples_ref_to_pred_fps(tmp_path: Path, capsys) -> None:
    from motionprior.motion.motion import resample

    walk = load_motion("walk")
    fast = resample(walk, 2 * walk.fps)  # 77 frames at ~60 fps
    path = save_npz(fast, tmp_path / "walk60.npz")
    assert main(["pose-error", "walk", str(path), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["ref_resampled"] and r["aligned_frames"] == 39
    assert r["time_aligned_m"] < 1e-6  # back at walk's own frame times
    assert r["dtw_m"] < 2e-3


def test_pose_error_cmu_walk_against_isaacgymenvs_walk(shared_data: Path, capsys) -> None:
    # CMU 07_01 walks along -y, the IsaacGymEnvs walk along +x: the same gait once headings
    # agree (e5b0c69's world-axes, endpoint-pinned DTW printed 0.236 m)
    args = ["pose-error", str(shared_data / "cmu" / "07_01.bvh"),
            str(shared_data / "isaacgymenvs" / "amp_humanoid_walk.npy"), "--json"]
    assert main(args) == 0
    r = json.loads(capsys.readouterr().out)
    assert 0.02 < r["dtw_m"] <= 0.06
    assert main([*args, "--world"]) == 0
    assert json.loads(capsys.readouterr().out)["dtw_m"] > 0.15


def test_help_comes_from_docstrings(capsys) -> None:
    assert main(["motion", "convert", "--help"]) == 0
    out = capsys.readouterr().out
    assert "motionprior motion convert" in out and "Drop frames repeating" in out
    assert main(["pose-error", "--help"]) == 0
    assert "Phase-robust DTW" in capsys.readouterr().out
