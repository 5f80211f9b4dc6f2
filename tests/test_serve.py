"""`motionprior serve`: the viser viewer in a real headless Chromium (page loads, the character
is drawn, the frame slider moves it), clip selection, and the capsule primitive."""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from functools import partial

import numpy as np
import pytest

from motionprior.viz.browser import find_chromium
from motionprior.viz.viewer import capsule_mesh

needs_chromium = pytest.mark.skipif(
    find_chromium() is None,
    reason="chromium not installed (Debian package `chromium`): run scripts/install_viz_deps.sh")
WIDTH, HEIGHT = 960, 540


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def viewer():
    from motionprior.motion.io import load_motion
    from motionprior.viz.playback import motion_playback
    from motionprior.viz.viewer import Viewer

    clips = {name: load_motion(name) for name in ("walk", "run")}
    v = Viewer({n: partial(motion_playback, n, m, 30.0, None) for n, m in clips.items()},
               port=_free_port(), play=False)
    yield v
    v.close()


def _scene(img: np.ndarray) -> np.ndarray:
    # 10% to 60% of the page's width: the 3D view around the character, clear of the control
    # panel (whose text changes with every frame) and of the axes gizmo in the corner
    w = img.shape[1]
    return img[:, w // 10: int(w * 0.6)].astype(int)


def _bluish(img: np.ndarray) -> np.ndarray:
    """Mask of the character's pixels: its slate blue, unlike the neutral grey floor and UI."""
    return (img[..., 2] - img[..., 0]) > 25


@needs_chromium
def test_viewer_in_headless_chromium_shows_character_and_slider_moves_it(viewer):
    from motionprior.viz.browser import Chromium

    assert viewer.server.get_host() == "127.0.0.1"  # loopback unless asked otherwise
    with Chromium(WIDTH, HEIGHT) as browser:
        browser.navigate(viewer.capture_url)
        deadline = time.monotonic() + 60
        while not viewer.server.get_clients():  # the page's websocket has connected
            assert time.monotonic() < deadline, "the page never connected to the viewer"
            time.sleep(0.2)
        first = browser.settled_screenshot()
        assert first.shape == (HEIGHT, WIDTH, 3)
        assert "Connected" in browser.evaluate("document.body.innerText")

        viewer.set_visible(False)
        empty = browser.settled_screenshot(differs_from=first)
        drawn = np.abs(_scene(first) - _scene(empty)).max(-1) > 30
        assert drawn.sum() > 500, "the character should cover part of the view"
        body = _bluish(_scene(first))
        assert (body & drawn).sum() > 0.8 * body.sum() and not _bluish(_scene(empty)).any()
        viewer.set_visible(True)
        back = _scene(browser.settled_screenshot(differs_from=empty))
        # shown again at the same frame: the same picture
        assert (np.abs(back - _scene(first)).max(-1) > 30).sum() < 0.02 * drawn.sum()

        viewer.frame.value = 18  # scrub through viser's Python API, as the GUI slider does
        moved = _bluish(_scene(browser.settled_screenshot(differs_from=first)))
        assert 0.5 < moved.sum() / body.sum() < 2.0
        # the silhouettes differ even when laid over each other: the pose changed, not only
        # the character's place
        shift = np.round(np.argwhere(body).mean(0) - np.argwhere(moved).mean(0)).astype(int)
        aligned = np.roll(moved, tuple(shift), axis=(0, 1))
        assert (aligned ^ body).sum() > 0.2 * body.sum(), "the pose should follow the slider"
        assert "frame 18 / " in browser.evaluate("document.body.innerText")


def test_clip_dropdown_switches_clip_and_frame_range(viewer):
    assert viewer.clip.visible and set(viewer.clip.options) == {"walk", "run"}
    viewer.frame.value = 10
    viewer.clip.value = "run"
    pb = viewer.current[0]
    assert pb.name == "run" and viewer.frame.value == 0
    assert viewer.frame.max == pb.num_frames - 1
    viewer.clip.value = "walk"
    assert viewer.current[0].name == "walk"


def test_geom_frames_follow_mujoco_kinematics(viewer):
    import mujoco

    pb = viewer.current[0]
    gf = viewer.geom_frames(pb.qpos[[0, 20], 0])
    d = mujoco.MjData(viewer.model)
    d.qpos[:] = pb.qpos[20, 0]
    mujoco.mj_kinematics(viewer.model, d)
    np.testing.assert_allclose(gf.pos[1], d.geom_xpos[1:])  # geom 0 is the floor plane
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, gf.wxyz[1, 3])
    np.testing.assert_allclose(mat, d.geom_xmat[4], atol=1e-12)
    assert not np.allclose(gf.pos[0], gf.pos[1])


def test_capsule_mesh_is_closed_and_has_the_capsule_shape():
    r, h = 0.05, 0.1
    v, f = capsule_mesh(r, h)
    # distance of every vertex to the axis segment is the radius
    z = np.clip(v[:, 2], -h, h)
    dist = np.linalg.norm(v - np.stack([0 * z, 0 * z, z], -1), axis=1)
    np.testing.assert_allclose(dist, r, atol=1e-6)
    assert np.isclose(v[:, 2].max(), h + r) and np.isclose(v[:, 2].min(), -h - r)
    # closed surface: every undirected edge is shared by exactly two faces
    edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert np.all(counts == 2)
    # outward normals: faces point away from the axis
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    c = v[f].mean(1)
    c_axis = np.stack([0 * c[:, 2], 0 * c[:, 2], np.clip(c[:, 2], -h, h)], -1)
    ok = np.linalg.norm(n, axis=1) > 1e-12
    assert np.all(np.einsum("ij,ij->i", n[ok], (c - c_axis)[ok]) > 0)


@needs_chromium
def test_serve_cli_screenshot(tmp_path):
    out = tmp_path / "viewer.png"
    proc = subprocess.run(
        [sys.executable, "-m", "motionprior.cli.main", "serve", "walk", "--port",
         str(_free_port()), "--screenshot", str(out), "--window", "640", "360"],
        capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    from PIL import Image

    img = np.asarray(Image.open(out).convert("RGB"))
    assert img.shape == (360, 640, 3)
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 50  # a drawn scene, not a blank page
