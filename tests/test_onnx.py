"""ONNX export of the shipped walking policy, run in onnxruntime against the torch actor."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from motionprior.cli.main import main

ort = pytest.importorskip("onnxruntime")
REPO = Path(__file__).resolve().parents[1]


def test_onnx_actor_matches_torch_on_recorded_observations(tmp_path: Path, capsys):
    from motionprior.env.imitation import ImitationEnv
    from motionprior.train.data import build_library
    from motionprior.train.onnx_export import load_actor

    out = tmp_path / "walk.onnx"
    assert main(["export", str(REPO / "checkpoints" / "walk"), "-o", str(out)]) == 0
    assert "obs 81 -> actions 28" in capsys.readouterr().out
    actor, num_obs, _ = load_actor(REPO / "checkpoints" / "walk")
    from motionprior.train.checkpoint import load_policy

    cfg, _, _ = load_policy(REPO / "checkpoints" / "walk")
    env = ImitationEnv(replace(cfg.env, num_envs=8, nthread=1), build_library(cfg.motion))
    obs, recorded = env.reset(), []
    with torch.no_grad():
        for _ in range(30):  # observations of the policy walking, not random inputs
            recorded.append(obs.clone())
            obs = env.step(actor(obs))[0]
    obs = torch.cat(recorded)
    session = ort.InferenceSession(str(out), providers=["CPUExecutionProvider"])
    got = session.run(["action"], {"obs": obs.numpy().astype(np.float32)})[0]
    with torch.no_grad():
        want = actor(obs).numpy()
    assert got.shape == (240, 28)
    np.testing.assert_allclose(got, want, atol=1e-5, rtol=0)
    assert np.abs(want).max() > 0.1  # a real policy's actions, not zeros


def test_export_refuses_a_bad_output(tmp_path: Path, capsys):
    assert main(["export", str(REPO / "checkpoints" / "walk"), "-o",
                 str(tmp_path / "walk.pt")]) == 2
    assert "output must be a .onnx file" in capsys.readouterr().err
    assert main(["export", str(tmp_path / "none"), "-o", str(tmp_path / "a.onnx")]) == 2
    assert list(tmp_path.iterdir()) == []


def test_export_needs_neither_the_training_data_nor_shared(tmp_path: Path, capsys):
    # a checkpoint describes its own policy: its config names a dataset that is gone
    from motionprior.train.checkpoint import load_checkpoint, save_checkpoint, slim_policy

    state = load_checkpoint(REPO / "checkpoints" / "walk" / "policy.pt")
    gone = tmp_path / "gone" / "cmu_walks.npz"
    state = {**state, "config": state["config"].replace("motion: walk",
                                                        f"motion: {gone}", 1)}
    assert f"motion: {gone}" in state["config"]
    save_checkpoint(tmp_path / "run" / "policy.pt", slim_policy(state))
    out = tmp_path / "p.onnx"
    assert main(["export", str(tmp_path / "run"), "-o", str(out)]) == 0, capsys.readouterr()
    assert "obs 81 -> actions 28" in capsys.readouterr().out and out.stat().st_size > 0


def test_a_newer_checkpoint_version_is_refused_in_one_line(tmp_path: Path, capsys):
    from motionprior.train.checkpoint import load_checkpoint, save_checkpoint

    state = load_checkpoint(REPO / "checkpoints" / "walk" / "policy.pt")
    save_checkpoint(tmp_path / "new.pt", {**state, "version": 9})
    assert main(["export", str(tmp_path / "new.pt"), "-o", str(tmp_path / "x.onnx")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "new.pt" in err
    assert "motionprior-policy version 9 is newer than this motionprior reads (up to 1)" in err
    assert not (tmp_path / "x.onnx").exists()
