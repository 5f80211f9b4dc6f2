"""Dataset manifests, `data build` (retarget, trim, mirror, split, report), packed datasets,
and training on one."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_retarget_bvh import cmu_named

from motionprior.characters.humanoid28 import BODY_NAMES
from motionprior.cli.main import main
from motionprior.datasets.build import build, drawn_split, stats
from motionprior.datasets.manifest import read_dataset_manifest
from motionprior.motion import bvh_humanoid28 as BH
from motionprior.motion.bvh import format_bvh
from motionprior.motion.dataset import is_dataset, load_dataset, save_dataset
from motionprior.motion.errors import MotionFileError
from motionprior.motion.io import load_motion
from motionprior.motion.mirror import mirror
from motionprior.motion.npz import save_npz
from motionprior.sim.kinematics import with_kinematics
from motionprior.train.data import build_library


@pytest.fixture()
def captures(tmp_path: Path) -> Path:
    """A folder of two CMU-named captures (the built-in walk) and one malformed file."""
    walk = load_motion("walk")
    src = cmu_named(BH.to_bvh(walk.root_pos, walk.root_quat, walk.joint_pos, walk.fps, "cm"))
    text = format_bvh(src)
    (tmp_path / "caps").mkdir()
    (tmp_path / "caps" / "a.bvh").write_text(text)
    (tmp_path / "caps" / "b.bvh").write_text(text)
    (tmp_path / "caps" / "broken.bvh").write_text(text.split("MOTION")[0])
    return tmp_path


def _manifest(folder: Path, body: str) -> Path:
    path = folder / "set.yaml"
    path.write_text(body)
    return path


def test_mirror_reflects_every_body_onto_its_partner():
    walk = with_kinematics(load_motion("walk"))
    mirrored = with_kinematics(mirror(walk))
    partner = [BODY_NAMES.index(n.replace("left_", "@").replace("right_", "left_")
                                .replace("@", "right_")) for n in BODY_NAMES]
    np.testing.assert_allclose(mirrored.body_pos, walk.body_pos[:, partner] * [1, -1, 1],
                               atol=1e-9)
    assert mirrored.name == "walk-mirror" and mirrored.fixes[-1] == "mirror"


def test_build_retargets_trims_mirrors_splits_and_reports(captures: Path):
    path = _manifest(captures, """
root: caps
clips:
  - file: walk
    split: test
  - glob: "[ab].bvh"
    weight: 2.0
    mirror: true
    trim: [0.2, 1.0]
    ground: frame
  - glob: broken.bvh
""")
    data = build(read_dataset_manifest(path))
    names = [m.name for m in data.motions]
    assert names == ["walk", "a", "a-mirror", "b", "b-mirror"]
    assert data.splits == ("test", "train", "train", "train", "train")
    assert data.weights == (1.0, 2.0, 2.0, 2.0, 2.0)
    a = data.motions[1]
    assert a.num_frames == int(round(1.0 * a.fps)) - int(round(0.2 * a.fps)) + 1
    assert a.fixes[-2:] == ("trim 0.2-1 s", "ground-frame") and not a.loop
    low = with_kinematics(a).body_pos[:, [BODY_NAMES.index("right_foot"),
                                          BODY_NAMES.index("left_foot")], 2].min(1)
    assert np.all(low > 0.0)  # body origins above the floor once a foot corner touches it
    rows = {r["name"]: r for r in data.report["clips"]}
    assert rows["a"]["retarget"]["unit"] == "cm" and rows["a"]["split"] == "train"
    assert rows["broken"]["skipped"].startswith("line ")  # the reader's own message
    s = stats(data)
    assert s["train"]["clips"] == 4 and s["test"]["clips"] == 1
    assert s["train"]["weight"] == 8.0 and [r["name"] for r in s["skipped"]] == ["broken"]
    out = captures / "set.npz"
    save_dataset(data, out)
    assert is_dataset(out)
    back = load_dataset(out)
    assert back.splits == data.splits and back.report == data.report
    for m, n in zip(back.motions, data.motions, strict=True):
        np.testing.assert_array_equal(m.joint_pos, n.joint_pos)
        assert (m.name, m.fps, m.loop, m.fixes) == (n.name, n.fps, n.loop, n.fixes)
    library = build_library(str(out))  # training sees the train split only
    assert library.num_clips == 4
    np.testing.assert_allclose(library.weights.numpy(), [0.25] * 4)


def test_drawn_split_is_stable_per_name_and_near_its_fraction():
    names = [f"clip{i}" for i in range(2000)]
    test = [drawn_split(n, 0.25, 0) == "test" for n in names]
    assert 0.22 < np.mean(test) < 0.28
    assert test == [drawn_split(n, 0.25, 0) == "test" for n in names]
    assert test != [drawn_split(n, 0.25, 1) == "test" for n in names]


@pytest.mark.parametrize("body, words", [
    ("clips: [{glob: '*.fbx'}]", "glob '*.fbx' matches no file"),
    ("clips: [{file: walk, glob: '*.bvh'}]", "exactly one of 'glob' and 'file'"),
    ("clips: [{file: walk, weigth: 2}]", "unknown key 'weigth' (did you mean 'weight'?)"),
    ("clips: [{file: walk, trim: [1.0, 0.5]}]", "'trim' end 0.5 is not after its start"),
    ("clips: [{file: walk, split: val}]", "'split' must be train or test"),
    ("clips: [{file: walk, ground: yes}]", "'ground' must be clip or frame"),
    ("clips: [{file: walk, mirror: 1}]", "'mirror' must be true or false"),
    ("clip: [{file: walk}]", "unknown key 'clip' (did you mean 'clips'?)"),
    ("test_fraction: 1.5\nclips: [{file: walk}]", "'test_fraction' must be below 1"),
    ("clips: [{file: walk, split: test}]", "no train clip with a positive weight"),
    ("clips: [{glob: broken.bvh}]", "every clip was skipped: broken: line"),
])
def test_bad_manifests_are_one_line_errors(captures: Path, body: str, words: str):
    path = _manifest(captures, "root: caps\n" + body)
    with pytest.raises(MotionFileError) as err:
        build(read_dataset_manifest(path))
    assert str(err.value).startswith(f"{path}: ") and words in str(err.value)


def test_cli_build_and_stats(captures: Path, capsys):
    path = _manifest(captures, "root: caps\nclips:\n  - glob: a.bvh\n  - file: walk\n")
    out = captures / "d.npz"
    assert main(["data", "build", str(path), "-o", str(out), "--no-progress"]) == 0
    assert "wrote" in capsys.readouterr().out
    assert main(["data", "stats", str(out)]) == 0
    assert capsys.readouterr().out.startswith("train: 2 clips")
    bad = _manifest(captures, "root: caps\nclips: [{glob: none.bvh}]\n")
    assert main(["data", "build", str(bad), "-o", str(captures / "e.npz")]) == 2
    assert not (captures / "e.npz").exists()


def test_a_clip_file_is_not_a_dataset(tmp_path: Path):
    clip = tmp_path / "walk.npz"
    save_npz(load_motion("walk"), clip)
    assert not is_dataset(clip)
    with pytest.raises(MotionFileError, match="not a motionprior-dataset file: missing keys"):
        load_dataset(clip)


def test_a_manifest_is_training_data_and_a_reference(tmp_path) -> None:
    # the one manifest format serves `train --motion`, `eval --reference` and the viewers
    from motionprior.motion.io import reference_name
    from motionprior.train.data import build_library
    from motionprior.train.evaluation import evaluate_checkpoint
    from motionprior.viz.playback import load_clips

    manifest = tmp_path / "two.yaml"
    manifest.write_text("test_fraction: 0\nclips:\n  - file: walk\n  - file: run\n"
                        "    weight: 3\n")
    lib = build_library(str(manifest))
    assert [m.name for m in lib.motions] == ["walk", "run"]
    assert lib.weights.tolist() == [0.25, 0.75]
    assert list(load_clips(manifest)) == ["walk", "run"]
    shipped = Path(__file__).resolve().parents[1] / "checkpoints" / "walk" / "policy.pt"
    result, _ = evaluate_checkpoint(shipped, 2, 1.0, (str(manifest),), tmp_path / "e.json")
    name = reference_name(manifest)
    walk, run = (result[f"dtw_local_pose_error_m/{name}/{c}"] for c in ("walk", "run"))
    assert walk < run  # a walking policy is nearer the walk than the run


@pytest.mark.slow
def test_train_on_the_cmu_walks_manifest(shared_data, tmp_path) -> None:
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    p = subprocess.run([sys.executable, "-m", "motionprior.cli.main", "train", "--motion",
                        str(root / "configs" / "datasets" / "cmu_walks.yaml"), "--out",
                        str(tmp_path / "run"), "--max-samples", "256", "--env.num-envs", "16",
                        "--num-steps", "16", "--eval-every", "0", "--no-progress",
                        "--env.nthread", "1", "--disc.batch-size", "64"],
                       capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "run" / "policy.pt").is_file()
