"""Hostile input through the `motionprior` CLI: exit status 2, one stderr line
`error: PATH: problem`, no traceback, nothing written."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hostile_cases import (
    CASES,
    MANIFEST,
)
from hostile_writers import (
    _dm,
    _key,
    _npz,
    _payload,
    _set_rows,
    _text,
)

from motionprior.cli.main import main
from motionprior.errors import InputFileError
from motionprior.train.checkpoint import save_checkpoint
from motionprior.train.config import TrainConfig, read_config

pytestmark = pytest.mark.usefixtures("one_torch_thread")


# --------------------------------------------------------------------------- CLI

CLI = [sys.executable, "-m", "motionprior.cli.main"]
# If a regression let a bad manifest through, the run would end in seconds, not train for long.
TINY = ["--env.num-envs", "2", "--num-steps", "2", "--max-samples", "4", "--eval-every", "0",
        "--disc.batch-size", "4", "--env.nthread", "1"]


def _expect_cli(rc: int, err: str, path: Path, words: str) -> None:
    lines = err.splitlines()
    assert rc == 2, err
    assert len(lines) == 1, err
    assert lines[0].startswith(f"error: {path}: "), lines[0]
    assert words in lines[0], lines[0]
    assert "Traceback" not in err


def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(CLI + args, cwd=cwd, capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def num_obs() -> int:
    """The observation width `motionprior eval` builds the walk policy with."""
    from motionprior.env.imitation import ImitationEnv
    from motionprior.train.data import build_library

    cfg = TrainConfig()
    env_cfg = replace(cfg.env, tracking=cfg.reward == "tracking", num_envs=1)
    return ImitationEnv(env_cfg, build_library(cfg.motion)).num_obs


@pytest.mark.parametrize("case", [("deepmimic", "nan"), ("deepmimic", "loop_number"),
                                  ("poselib", "zero_quat"), ("npz", "teleport"),
                                  ("npz", "png")])
def test_cli_motion_info_subprocess(case: tuple[str, str], tmp_path: Path) -> None:
    writer, words = CASES[case]
    src = writer(tmp_path)
    p = _run(["motion", "info", str(src)], tmp_path)
    _expect_cli(p.returncode, p.stderr, src, words)
    assert p.stdout == ""


@pytest.mark.parametrize("case", [("deepmimic", "string_number"), ("deepmimic", "absurd_duration"),
                                  ("poselib", "fps_absurd"), ("poselib", "code_execution"),
                                  ("npz", "zero_quat"), ("npz", "truncated")])
def test_cli_motion_convert_writes_nothing(case: tuple[str, str], tmp_path: Path,
                                           capsys) -> None:
    writer, words = CASES[case]
    src = writer(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    out = tmp_path / "out.npz"
    rc = main(["motion", "convert", str(src), str(out), "--dedup"])
    _expect_cli(rc, capsys.readouterr().err, src, words)
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no output, no temp file
    assert not (tmp_path / "pwned").exists()


def test_cli_convert_subprocess(tmp_path: Path) -> None:
    src = _dm(_key("Loop", 3))(tmp_path)
    p = _run(["motion", "convert", str(src), str(tmp_path / "out.npz")], tmp_path)
    _expect_cli(p.returncode, p.stderr, src,
                "'Loop' must be a string ('wrap' or 'none'), got int 3")
    assert not (tmp_path / "out.npz").exists()


def test_cli_eval_nan_weights_subprocess(tmp_path: Path, num_obs: int) -> None:
    payload = _payload(num_obs)
    payload["trainer"]["ppo"]["policy"]["critic.2.weight"][0, 0] = float("nan")
    save_checkpoint(tmp_path / "policy.pt", payload)
    p = _run(["eval", str(tmp_path / "policy.pt"), "--episodes", "1", "--seconds", "0.1"],
             tmp_path)
    _expect_cli(p.returncode, p.stderr, tmp_path / "policy.pt",
                "policy weights contain NaN or inf (in critic.2.weight)")
    assert sorted(x.name for x in tmp_path.iterdir()) == ["policy.pt"]  # no *_eval.json


@pytest.mark.parametrize("case", ["truncated", "code_execution", "config_renamed_key",
                                  "not_dict", "png"])
def test_cli_eval_refuses(case: str, tmp_path: Path, capsys) -> None:
    writer, words = CASES[("checkpoint", case)]
    path = writer(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    rc = main(["eval", str(path), "--episodes", "1", "--seconds", "0.1"])
    _expect_cli(rc, capsys.readouterr().err, path, words)
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert not (tmp_path / "pwned").exists()


def test_cli_train_manifest_typo_subprocess(tmp_path: Path) -> None:
    manifest = _text("m.yaml", MANIFEST.replace("weight: 0.5", "weigth: 0.5"))(tmp_path)
    p = _run(["train", "--motion", str(manifest), "--out", str(tmp_path / "run"),
              "--no-progress"] + TINY, tmp_path)
    _expect_cli(p.returncode, p.stderr, manifest,
                "clips[1]: unknown key 'weigth' (did you mean 'weight'?)")
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("manifest", [
    "clips:\n  - file: walk\n    weight: 0\n",
    "clips:\n  - file: walk\n    weight: true\n",
    "clip:\n  - file: walk\n",
    "motions:\n  - file: walk\n",
])
def test_cli_train_bad_manifest(manifest: str, tmp_path: Path, capsys) -> None:
    path = _text("m.yaml", manifest)(tmp_path)
    rc = main(["train", "--motion", str(path), "--out", str(tmp_path / "run"), "--no-progress"]
              + TINY)
    _expect_cli(rc, capsys.readouterr().err, path, "")
    assert not (tmp_path / "run").exists()


def test_cli_train_manifest_naming_a_bad_clip(tmp_path: Path, capsys) -> None:
    clip = _npz(root_pos=_set_rows(7, 2, np.nan))(tmp_path)
    # relative to the manifest; a good clip beside it does not hide it
    path = _text("m.yaml", f"clips:\n  - file: walk\n  - file: {clip.name}\n")(tmp_path)
    rc = main(["train", "--motion", str(path), "--out", str(tmp_path / "run"), "--no-progress"]
              + TINY)
    # the line names the manifest and the clip with the clip's problem
    _expect_cli(rc, capsys.readouterr().err, path,
                f"clip {clip.stem}: NaN or inf in 'root_pos' frame 7")
    assert not (tmp_path / "run").exists()


# --------------------------------------------------------------------------- YAML parser


@pytest.mark.parametrize("text", ["seed: 2020-13-45\n", "[" * 5000])
def test_config_yaml_parser_errors_name_the_file(text: str, tmp_path: Path) -> None:
    path = _text("c.yaml", text)(tmp_path)
    with pytest.raises(InputFileError) as err:
        read_config(path)
    assert str(err.value).startswith(f"{path}: invalid YAML (")
