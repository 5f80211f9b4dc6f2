"""Offscreen videos of a `Playback`: tracking camera, translucent reference ghost, pose-error
overlay, several worlds tiled in a grid; mp4 through imageio-ffmpeg or GIF through Pillow.

`viz.gl.configure_offscreen_gl()` must run before `mujoco` is first imported in the process.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from motionprior.viz.playback import Playback, place_ghost

GHOST_RGBA = (1.0, 0.55, 0.15, 0.35)
BACKGROUND = (24, 24, 28)


@dataclass(frozen=True)
class CameraConfig:
    distance: float = 4.0
    """Camera distance from the tracked root (m)."""
    azimuth: float = 90.0
    """Camera azimuth (degrees; 90 looks along +y, so walking along +x goes left to right)."""
    elevation: float = -12.0
    """Camera elevation (degrees; negative looks down)."""
    height: float = 0.8
    """Height of the look-at point (m): fixed rather than the root's, so gait bob and falls do
    not shake the view."""


def grid_shape(worlds: int) -> tuple[int, int]:
    """(rows, cols) of the tile grid: as square as possible, wider than tall."""
    cols = math.ceil(math.sqrt(worlds))
    return math.ceil(worlds / cols), cols


class FrameRenderer:
    """Renders one tile: the character at qpos, optionally a ghost at a second qpos."""

    def __init__(self, width: int, height: int, camera: CameraConfig, shadows: bool = True,
                 ghost_rgba: tuple[float, float, float, float] = GHOST_RGBA):
        import mujoco

        from motionprior.characters import humanoid28

        self._mj = mujoco
        self.model = humanoid28.build_model()
        vis = self.model.vis.global_
        vis.offwidth, vis.offheight = max(vis.offwidth, width), max(vis.offheight, height)
        self.data, self.ghost = mujoco.MjData(self.model), mujoco.MjData(self.model)
        self.renderer = mujoco.Renderer(self.model, height, width)
        # shadow maps triple the frame time on the CPU rasteriser
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = shadows
        self.option, self.perturb = mujoco.MjvOption(), mujoco.MjvPerturb()
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance, self.camera.azimuth = camera.distance, camera.azimuth
        self.camera.elevation = camera.elevation
        self.look_height = camera.height
        self.ghost_rgba = np.asarray(ghost_rgba, dtype=np.float32)

    def render(self, qpos: np.ndarray, ghost_qpos: np.ndarray | None = None) -> np.ndarray:
        mj = self._mj
        self.data.qpos[:] = qpos
        mj.mj_forward(self.model, self.data)
        self.camera.lookat[:] = (qpos[0], qpos[1], self.look_height)  # track the root
        self.renderer.update_scene(self.data, self.camera, self.option)
        if ghost_qpos is not None:
            # the ghost is a second MjData of the same model: its moving geoms are appended to
            # the scene and made translucent (the floor is static and is not added twice)
            self.ghost.qpos[:] = ghost_qpos
            mj.mj_forward(self.model, self.ghost)
            scene = self.renderer.scene
            first = scene.ngeom
            mj.mjv_addGeoms(self.model, self.ghost, self.option, self.perturb,
                            mj.mjtCatBit.mjCAT_DYNAMIC, scene)
            for i in range(first, scene.ngeom):
                g = scene.geoms[i]
                g.rgba[:] = self.ghost_rgba
                # mjv_addGeoms set these from the opaque model colour: blend, and cast no shadow
                g.transparent, g.castshadow = 1, 0
        return self.renderer.render()

    def close(self) -> None:
        self.renderer.close()


def _font(size: int):
    from PIL import ImageFont

    return ImageFont.load_default(size=size)  # Pillow's bundled scalable font


def overlay(tile: np.ndarray, lines: list[str]) -> np.ndarray:
    """Text lines drawn at the tile's top-left corner, white on a dark shadow."""
    from PIL import Image, ImageDraw

    img = Image.fromarray(tile)
    draw = ImageDraw.Draw(img)
    size = max(10, tile.shape[0] // 22)
    font = _font(size)
    y = size // 2
    for line in lines:
        draw.text((size // 2 + 1, y + 1), line, fill=(0, 0, 0), font=font)
        draw.text((size // 2, y), line, fill=(255, 255, 255), font=font)
        y += int(size * 1.3)
    return np.asarray(img)


def _lines(pb: Playback, frame: int, world: int) -> list[str]:
    lines = [f"t {frame / pb.fps:5.2f} s" + (f"   world {world}" if pb.num_worlds > 1 else "")]
    if pb.pose_error is not None:
        e = pb.pose_error[: frame + 1, world]
        lines += [f"pose error {e[-1]:.3f} m   mean {e.mean():.3f} m",
                  "(matched as eval: heading frame)"]
    if pb.resets is not None and pb.resets[frame, world]:
        lines.append(f"falls {int(pb.resets[frame, world])}")
    return lines


def frames(pb: Playback, width: int, height: int, camera: CameraConfig, ghost: bool = True,
           ghost_anchor: str = "character", ghost_offset: tuple[float, float] = (0.0, 0.0),
           text: bool = True, shadows: bool = True) -> Iterator[np.ndarray]:
    """(height, width, 3) uint8 frames: the worlds tiled in a grid, each with its overlay."""
    rows, cols = grid_shape(pb.num_worlds)
    tw, th = width // cols, height // rows
    if tw < 16 or th < 16:
        raise ValueError(f"tiles of {tw}x{th} px are too small; raise the resolution")
    show_ghost = ghost and pb.ghost_qpos is not None
    ghosts = None
    if show_ghost:
        ghosts = place_ghost(pb.qpos, pb.ghost_qpos, ghost_anchor, ghost_offset)
    r = FrameRenderer(tw, th, camera, shadows)
    try:
        for f in range(pb.num_frames):
            out = np.empty((height, width, 3), dtype=np.uint8)
            out[:] = BACKGROUND
            for w in range(pb.num_worlds):
                tile = r.render(pb.qpos[f, w], ghosts[f, w] if ghosts is not None else None)
                if text:
                    tile = overlay(tile, _lines(pb, f, w))
                y, x = (w // cols) * th, (w % cols) * tw
                out[y:y + th, x:x + tw] = tile
            yield out
    finally:
        r.close()


def write_video(path: Path, images: Iterator[np.ndarray], fps: float,
                on_frame: Callable[[int], None] | None = None) -> int:
    """Write frames to `path` (.mp4: H.264 by imageio-ffmpeg's bundled ffmpeg; .gif: Pillow);
    returns the number of frames written."""
    path.parent.mkdir(parents=True, exist_ok=True)
    suffix = path.suffix.lower()
    if suffix == ".gif":
        return _write_gif(path, images, fps, on_frame)
    if suffix != ".mp4":
        raise ValueError(f"unsupported video format {path.suffix!r}; use .mp4 or .gif")
    import imageio.v2 as imageio

    # macro_block_size=1: keep the requested size (imageio would otherwise pad to 16 px)
    writer = imageio.get_writer(path, format="FFMPEG", mode="I", fps=fps, codec="libx264",
                                pixelformat="yuv420p", quality=7, macro_block_size=1,
                                ffmpeg_log_level="error")
    n = 0
    try:
        for n, img in enumerate(images, 1):
            writer.append_data(img)
            if on_frame:
                on_frame(n)
    finally:
        writer.close()
    return n


def _write_gif(path: Path, images: Iterator[np.ndarray], fps: float,
               on_frame: Callable[[int], None] | None) -> int:
    from PIL import Image

    frames_: list[Image.Image] = []
    for n, img in enumerate(images, 1):
        # 64 colours per frame keep a README-sized file; the scene has few hues
        frames_.append(Image.fromarray(img).quantize(colors=64, method=Image.Quantize.MEDIANCUT))
        if on_frame:
            on_frame(n)
    if not frames_:
        raise ValueError("no frames to write")
    frames_[0].save(path, save_all=True, append_images=frames_[1:], loop=0, optimize=True,
                    duration=round(1000 / fps), disposal=1)
    return len(frames_)
