"""`motionprior view` without a display: one plain line on stderr and exit status 2."""

from __future__ import annotations

import sys

import pytest

from motionprior.cli import view_cmd
from motionprior.cli.main import main


@pytest.fixture
def no_display(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")


def test_no_display_exits_2_with_one_line(no_display, monkeypatch, capsys):
    def must_not_play(*args):
        raise AssertionError("the viewer must not start without a display")

    monkeypatch.setattr(view_cmd, "play", must_not_play)
    assert main(["view", "walk"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("no display: ") and "motionprior render" in lines[0]


@pytest.mark.parametrize("var", ["DISPLAY", "WAYLAND_DISPLAY"])
def test_either_display_variable_starts_the_viewer(no_display, monkeypatch, var):
    monkeypatch.setenv(var, ":0" if var == "DISPLAY" else "wayland-0")
    calls = []
    monkeypatch.setattr(view_cmd, "play", lambda *a: calls.append(a) or 0)
    assert view_cmd.main(["walk", "--speed", "0.5"]) == 0
    assert calls == [("walk", 0.5, True)]


class FakeViewer:
    """Stands in for launch_passive's handle: records the pose at each sync, closes after n."""

    def __init__(self, data, n: int):
        self.data, self.n, self.poses = data, n, []
        self.cam = type("Cam", (), {})()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def is_running(self) -> bool:
        return len(self.poses) < self.n

    def sync(self) -> None:
        self.poses.append(self.data.qpos.copy())


def test_play_loops_the_frames_at_the_clip_rate(monkeypatch):
    import mujoco.viewer
    import numpy as np

    from motionprior.motion.io import load_motion
    from motionprior.sim.kinematics import motion_qpos

    motion = load_motion("walk")
    viewers = []

    def launch(model, data):
        viewers.append(FakeViewer(data, motion.num_frames + 5))
        return viewers[-1]

    clock = [100.0]  # a fake clock that only sleeping advances
    monkeypatch.setattr(mujoco.viewer, "launch_passive", launch)
    monkeypatch.setattr(view_cmd.time, "perf_counter", lambda: clock[0])
    monkeypatch.setattr(view_cmd.time, "sleep", lambda s: clock.__setitem__(0, clock[0] + s))
    assert view_cmd.play("walk", 2.0, True) == 0
    qpos = motion_qpos(motion.root_pos, motion.root_quat, motion.joint_pos)
    expect = qpos[np.arange(motion.num_frames + 5) % motion.num_frames]
    np.testing.assert_allclose(np.array(viewers[0].poses), expect)
    # each frame was held 1 / (fps * speed) seconds
    assert clock[0] - 100.0 == pytest.approx((motion.num_frames + 5) / (2.0 * motion.fps))
    assert viewers[0].cam.trackbodyid == 1
