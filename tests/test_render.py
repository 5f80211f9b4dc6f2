"""`motionprior render`: videos of a clip and of a policy with its ghost, read back and checked;
the rollout behind them (time-synchronised ghost, per-frame pose error)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from motionprior.viz import gl
from motionprior.viz.playback import PolicySource, motion_playback, place_ghost
from motionprior.viz.video import grid_shape

CLI = [sys.executable, "-m", "motionprior.cli.main"]
needs_gl = pytest.mark.skipif(
    not any(gl._library_present(b) for b in gl.BACKENDS),
    reason="no libEGL/libOSMesa for offscreen rendering: run scripts/install_viz_deps.sh")


def _run(args: list[str], timeout: float = 300) -> str:
    proc = subprocess.run(CLI + args, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc.stdout


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("run") / "tiny"
    _run(["train", "--preset", "walk", "--out", str(out), "--max-samples", "2048",
          "--env.num-envs", "64", "--num-steps", "16", "--eval-every", "0", "--no-progress"])
    return out


def _read(path: Path) -> np.ndarray:
    import imageio.v3 as iio

    return iio.imread(path)


@needs_gl
def test_walk_video_has_requested_size_and_frames_and_shows_the_character(tmp_path):
    out = tmp_path / "walk.mp4"
    # elevation 0 at the root's height puts the horizon on the middle row: the upper body
    # stands against the empty (black) sky in the top half, which the checks below use
    _run(["render", "walk", "-o", str(out), "--seconds", "2", "--fps", "15", "--width", "160",
          "--height", "120", "--camera.elevation", "0", "--camera.height", "0.9",
          "--no-text", "--no-progress"])
    video = _read(out)
    assert video.shape == (30, 120, 160, 3)
    last = video[-1].astype(int)  # 2.5 m walked: still centred only if the camera tracks
    sky = last[: 120 // 2 - 4]
    centre, sides = sky[:, 60:100].max(-1), np.concatenate([sky[:, :30], sky[:, -30:]], 1)
    assert sides.max() < 30, "background should be the empty sky"
    assert (centre > 60).sum() > 50, "character pixels should stand out in the middle"
    assert not np.array_equal(video[0], video[15]), "the character should move"


def _orange(frame: np.ndarray) -> int:
    f = frame.astype(int)
    return int(((f[..., 0] - f[..., 2]) > 35).sum())  # the ghost is the only warm colour


@needs_gl
def test_policy_video_with_ghost_grid_and_overlay(tiny_run, tmp_path):
    with_ghost, without = tmp_path / "ghost.mp4", tmp_path / "plain.mp4"
    common = [str(tiny_run), "--seconds", "1", "--fps", "10", "--width", "192", "--height",
              "96", "--worlds", "2", "--no-progress", "--no-shadows"]
    stdout = _run(["render", *common, "--ghost", "-o", str(with_ghost)])
    assert "mean_pose_error_m" in stdout
    _run(["render", *common, "--no-text", "-o", str(without)])
    ghost, plain = _read(with_ghost), _read(without)
    assert ghost.shape == plain.shape == (10, 96, 192, 3)
    assert _orange(plain[5]) == 0
    for tile in (ghost[5][:, :96], ghost[5][:, 96:]):  # two worlds side by side
        assert _orange(tile) > 20


def test_policy_rollout_ghost_is_time_synchronised_reference(tiny_run):
    from motionprior.motion.motion import interpolate
    from motionprior.sim.kinematics import motion_qpos

    src = PolicySource(tiny_run)
    pb = src.playback(0, fps=15.0, seconds=2.0, worlds=3)
    assert pb.qpos.shape == pb.ghost_qpos.shape == (30, 3, 35)
    assert pb.pose_error.shape == pb.resets.shape == (30, 3)
    # reset from the reference at its start: the character is the reference at frame 0
    np.testing.assert_allclose(pb.qpos[0], pb.ghost_qpos[0], atol=1e-6)
    assert np.all(pb.pose_error[0] < 1e-4)
    motion = src.library.motions[0]
    steps = np.floor(np.arange(30) / 15.0 * 30.0 + 1e-9)
    s = interpolate(motion, steps / 30.0)
    ref = motion_qpos(s["root_pos"], s["root_quat"], s["joint_pos"])
    first_reset = int(np.argmax(pb.resets[:, 0] > 0)) if pb.resets[:, 0].any() else 30
    assert first_reset > 1
    np.testing.assert_allclose(pb.ghost_qpos[:first_reset, 0], ref[:first_reset], atol=1e-6)
    assert np.all(np.isfinite(pb.pose_error)) and np.all(pb.pose_error >= 0)
    assert pb.pose_error[1:first_reset, 0].max() > 1e-4  # an untrained policy drifts off


def test_motion_playback_and_ghost_placement():
    from motionprior.motion.io import load_motion

    walk = load_motion("walk")
    pb = motion_playback("walk", walk, fps=30.0, seconds=None)
    assert pb.num_frames == round(walk.duration * 30) and pb.ghost_qpos is None
    q = np.zeros((2, 1, 35))
    g = np.ones((2, 1, 35))
    placed = place_ghost(q, g, "character", (0.5, -1.0))
    np.testing.assert_allclose(placed[..., :2], np.broadcast_to([0.5, -1.0], (2, 1, 2)))
    np.testing.assert_allclose(placed[..., 2:], 1.0)
    np.testing.assert_allclose(place_ghost(q, g, "reference")[..., :2], 1.0)
    with pytest.raises(ValueError):
        place_ghost(q, g, "elsewhere")


def test_grid_shape():
    assert [grid_shape(n) for n in (1, 2, 3, 4, 5, 9)] == [(1, 1), (1, 2), (2, 2), (2, 2),
                                                           (2, 3), (3, 3)]


def test_gl_backend_cannot_change_after_mujoco_import(monkeypatch):
    import mujoco  # noqa: F401  (imported, so its GL context class is already bound)

    monkeypatch.delenv("MUJOCO_GL", raising=False)
    with pytest.raises(RuntimeError, match="imported before"):
        gl.configure_offscreen_gl("egl")
    monkeypatch.setenv("MUJOCO_GL", "glfw")
    with pytest.raises(RuntimeError, match="egl or osmesa"):
        gl.configure_offscreen_gl()


def test_render_rejects_odd_size(tmp_path):
    proc = subprocess.run(CLI + ["render", "walk", "-o", str(tmp_path / "x.mp4"), "--width",
                                 "161"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "even" in proc.stderr
    assert not (tmp_path / "x.mp4").exists()


def test_overlay_error_is_the_evaluators_match_of_each_episode(tiny_run) -> None:
    # no GL needed: the overlay's numbers, per frame at the policy's own rate
    from motionprior.eval.policy_eval import prepared
    from motionprior.motion.pose_error import reference_match
    from motionprior.sim.kinematics import body_positions, fk_model
    from motionprior.viz.playback import PolicySource

    source = PolicySource(tiny_run)
    pb = source.playback(0, fps=30.0, seconds=3.0, worlds=2, random_start=True, seed=3)
    bodies = body_positions(fk_model(), pb.qpos.reshape(-1, pb.qpos.shape[-1]))
    bodies = bodies.reshape(pb.num_frames, pb.num_worlds, -1, 3)
    ref = prepared(source.library.motions[0], 1 / 30.0)
    for w in range(pb.num_worlds):
        first = pb.resets[:, w] == 0  # the world's first episode
        want = reference_match(bodies[first, w], ref)[0]
        np.testing.assert_allclose(pb.pose_error[first, w], want, atol=1e-9)
        assert pb.pose_error[first, w].mean() > 0.01  # an untrained policy is far off
