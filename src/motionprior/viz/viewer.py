"""Browser viewer (viser): the character's geoms as viser primitives posed per frame from
MuJoCo's geom_xpos/geom_xmat, the reference ghost, play/pause, a frame slider, clip selection.

Frames are precomputed (`viz.playback`), a clip the first time it is selected; the viewer only
poses primitives, so scrubbing is instant and a policy is never simulated while it plays.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from motionprior.viz.playback import Playback, place_ghost

CHARACTER_RGB = (120, 140, 176)
GHOST_RGB = (255, 140, 40)
GHOST_OPACITY = 0.4


def capsule_mesh(radius: float, half_length: float, n: int = 16) -> tuple[np.ndarray,
                                                                           np.ndarray]:
    """(vertices, faces) of a closed capsule along z, faces counter-clockwise from outside:
    a UV sphere split at its equator, the halves moved apart by the cylinder's length (viser
    has spheres, boxes and cylinders but no capsule)."""
    rings = n // 2  # latitude rings per hemisphere, poles excluded
    lat = np.concatenate([np.linspace(np.pi / 2, 0, rings + 1)[1:],
                          np.linspace(0, -np.pi / 2, rings + 1)[:-1]])
    shift = np.repeat([half_length, -half_length], rings)
    lon = np.linspace(0, 2 * np.pi, n, endpoint=False)
    la, lo = np.meshgrid(lat, lon, indexing="ij")
    ring_verts = np.stack([radius * np.cos(la) * np.cos(lo), radius * np.cos(la) * np.sin(lo),
                           radius * np.sin(la) + shift[:, None]], -1).reshape(-1, 3)
    top, bottom = len(ring_verts), len(ring_verts) + 1
    poles = [[0, 0, half_length + radius], [0, 0, -half_length - radius]]
    faces = []
    for j in range(n):
        k = (j + 1) % n
        faces.append((top, j, k))
        for i in range(len(lat) - 1):
            a, b = i * n + j, i * n + k
            faces += [(a, a + n, b), (b, a + n, b + n)]
        last = (len(lat) - 1) * n
        faces.append((last + j, bottom, last + k))
    verts = np.concatenate([ring_verts, poles])
    return verts.astype(np.float32), np.array(faces, dtype=np.int32)


@dataclass
class GeomFrames:
    """World poses of the character's geoms for every frame: (F, G, 3) and (F, G, 4) wxyz."""

    pos: np.ndarray
    wxyz: np.ndarray


class Viewer:
    """A viser server showing one `Playback` at a time, chosen from named, lazily built ones."""

    def __init__(self, sources: dict[str, Callable[[], Playback]], host: str = "127.0.0.1",
                 port: int = 8080, play: bool = True, follow: bool = True,
                 ghost_anchor: str = "character",
                 ghost_offset: tuple[float, float] = (0.0, 0.0)):
        import mujoco
        import viser

        from motionprior.characters import humanoid28

        if not sources:
            raise ValueError("nothing to show")
        self._mj = mujoco
        self.model = humanoid28.build_model()
        self._data = mujoco.MjData(self.model)
        m = self.model
        self._geoms = [g for g in range(m.ngeom) if m.geom_type[g] != mujoco.mjtGeom.mjGEOM_PLANE]
        self.sources, self._cache = sources, {}
        self.ghost_anchor, self.ghost_offset = ghost_anchor, ghost_offset
        self._lock = threading.RLock()
        self._hidden = False
        self._stop = threading.Event()

        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        s = self.server
        s.gui.configure_theme(control_width="medium", show_share_button=False)
        s.scene.set_up_direction("+z")
        s.initial_camera.position = (0.8, -2.8, 1.4)
        s.initial_camera.look_at = (0.0, 0.0, 0.75)
        # everything hangs under /world, which `follow` shifts to keep the character centred
        self._world = s.scene.add_frame("/world", show_axes=False)
        s.scene.add_grid("/world/floor", width=40.0, height=40.0, infinite_grid=True,
                         cell_size=0.5, section_size=1.0, plane_color=(235, 238, 242),
                         plane_opacity=1.0)
        self._char = self._add_character("/world/character", CHARACTER_RGB, None)
        self._ghost = self._add_character("/world/ghost", GHOST_RGB, GHOST_OPACITY)

        names = list(sources)
        self.clip = s.gui.add_dropdown("Clip", tuple(names), initial_value=names[0],
                                       visible=len(names) > 1)
        self.playing = s.gui.add_checkbox("Play", initial_value=play)
        self.speed = s.gui.add_slider("Speed", 0.1, 2.0, 0.1, 1.0)
        self.frame = s.gui.add_slider("Frame", 0, 1, 1, 0)
        self.show_ghost = s.gui.add_checkbox("Reference ghost", initial_value=True)
        self.follow = s.gui.add_checkbox("Follow character", initial_value=follow)
        self.info = s.gui.add_markdown("")
        self.frame.on_update(lambda _: self.show_frame(int(self.frame.value)))
        self.show_ghost.on_update(lambda _: self.show_frame(int(self.frame.value)))
        self.follow.on_update(lambda _: self.show_frame(int(self.frame.value)))
        self.clip.on_update(lambda _: self.select(self.clip.value))
        self.select(names[0])
        self._thread = threading.Thread(target=self._play_loop, daemon=True)
        self._thread.start()

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}/"

    @property
    def capture_url(self) -> str:
        """The page for screenshots: viser's client otherwise lowers its pixel ratio when it
        renders slowly (software WebGL), so the same scene could come out at two resolutions."""
        return self.url + "?fixedDpr=1"

    def _add_character(self, root: str, rgb: tuple[int, int, int], opacity: float | None):
        mj, m, scene = self._mj, self.model, self.server.scene
        handles = []
        for g in self._geoms:
            name, size, kind = f"{root}/{mj.mj_id2name(m, mj.mjtObj.mjOBJ_GEOM, g)}", \
                m.geom_size[g], m.geom_type[g]
            if kind == mj.mjtGeom.mjGEOM_SPHERE:
                h = scene.add_icosphere(name, radius=float(size[0]), color=rgb, opacity=opacity,
                                        subdivisions=2)
            elif kind == mj.mjtGeom.mjGEOM_CAPSULE:
                v, f = capsule_mesh(float(size[0]), float(size[1]))
                h = scene.add_mesh_simple(name, v, f, color=rgb, opacity=opacity)
            elif kind == mj.mjtGeom.mjGEOM_BOX:
                h = scene.add_box(name, color=rgb, dimensions=tuple(2 * size), opacity=opacity)
            else:
                raise ValueError(f"geom type {kind} has no viewer primitive")
            handles.append(h)
        return handles

    def geom_frames(self, qpos: np.ndarray) -> GeomFrames:
        """Geom world poses for (F, nq) configurations, by MuJoCo forward kinematics."""
        mj, m, d = self._mj, self.model, self._data
        pos = np.empty((len(qpos), len(self._geoms), 3))
        wxyz = np.empty((len(qpos), len(self._geoms), 4))
        for f, q in enumerate(qpos):
            d.qpos[:] = q
            mj.mj_kinematics(m, d)
            pos[f] = d.geom_xpos[self._geoms]
            for k, g in enumerate(self._geoms):
                mj.mju_mat2Quat(wxyz[f, k], d.geom_xmat[g])
        return GeomFrames(pos, wxyz)

    def select(self, name: str) -> None:
        """Show the named clip (computing its frames the first time) from frame 0."""
        with self._lock:
            if name not in self._cache:
                self.info.content = f"computing **{name}** ..."
                pb = self.sources[name]()
                char = self.geom_frames(pb.qpos[:, 0])
                ghost = None
                if pb.ghost_qpos is not None:
                    ghost = self.geom_frames(place_ghost(pb.qpos[:, 0], pb.ghost_qpos[:, 0],
                                                         self.ghost_anchor, self.ghost_offset))
                self._cache[name] = (pb, char, ghost)
            self.current = self._cache[name]
            pb = self.current[0]
            self.show_ghost.visible = pb.ghost_qpos is not None
            self.frame.max = max(pb.num_frames - 1, 1)
            if self.frame.value == 0:
                self.show_frame(0)
            else:
                self.frame.value = 0  # its callback shows frame 0

    def show_frame(self, i: int) -> None:
        """Pose the character (and ghost) at frame i of the current clip."""
        with self._lock:
            pb, char, ghost = self.current
            i = int(np.clip(i, 0, pb.num_frames - 1))
            root = pb.qpos[i, 0, :2]
            with self.server.atomic():
                self._world.position = (*(-root if self.follow.value else (0.0, 0.0)), 0.0)
                for k, h in enumerate(self._char):
                    h.visible = not self._hidden
                    h.position, h.wxyz = char.pos[i, k], char.wxyz[i, k]
                visible = ghost is not None and self.show_ghost.value and not self._hidden
                for k, h in enumerate(self._ghost):
                    h.visible = visible
                    if visible:
                        h.position, h.wxyz = ghost.pos[i, k], ghost.wxyz[i, k]
            text = f"**{pb.name}**  \nframe {i} / {pb.num_frames - 1}, t {i / pb.fps:.2f} s"
            if pb.pose_error is not None:
                text += f"  \npose error {pb.pose_error[i, 0]:.3f} m"
                text += f" (mean {pb.pose_error[:, 0].mean():.3f} m; heading frame, as eval)"
                if pb.resets[i, 0]:
                    text += f"  \nfalls {int(pb.resets[i, 0])}"
            self.info.content = text

    def _play_loop(self) -> None:
        # advancing the slider runs its callback, so playing and scrubbing share one path
        while not self._stop.wait(1.0 / self.current[0].fps / max(self.speed.value, 0.1)):
            if self.playing.value:
                with self._lock:
                    self.frame.value = (int(self.frame.value) + 1) % self.current[0].num_frames

    def set_visible(self, visible: bool) -> None:
        """Show or hide the character and its ghost (tests compare screenshots of both)."""
        with self._lock:
            self._hidden = not visible
            self.show_frame(int(self.frame.value))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.server.stop()
