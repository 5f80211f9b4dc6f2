"""The Tracking baseline's reference (DeepMimic, Peng et al. 2018): the clip at each world's
reference time, re-anchored to the character at every cycle, and what the policy observes of
it (the phase and the next reference frames in the character's heading frame).

Re-anchoring: a looping clip's root moves on by its cycle offset every cycle, so a reference
left in the world frame drifts away from a character that lags or turns slightly, and the
root-dependent terms (centre of mass, end effectors) lose their signal after a few cycles. At
every cycle boundary the reference is shifted on the ground so that its root's ground position
is the character's. Its heading is left alone, as in DeepMimic's humanoid walk
(`sync_char_root_pos true`, `sync_char_root_rot false`): turning the reference to the
character's heading each cycle would make a slow turn free, and the policy drifted off the
clip's heading by several degrees per cycle when it did (a root-relative pose error growing
from 0.014 to 0.18 m over 20 s).
"""

from __future__ import annotations

import numpy as np
import torch

from motionprior.env import features as F
from motionprior.env import rotations as R
from motionprior.env.rewards import centre_of_mass, tracking_reward
from motionprior.motion.library import MotionLibrary


def shifted(state: F.KinState, shift: torch.Tensor) -> F.KinState:
    """`state` moved by `shift` (N, 2) on the ground (orientations and velocities kept)."""
    off = torch.cat([shift, torch.zeros_like(shift[:, :1])], dim=-1)
    return F.KinState(state.root_pos + off, state.root_quat, state.root_lin_vel,
                      state.root_ang_vel, state.joint_pos, state.joint_vel,
                      state.key_pos + off[:, None])


def relative_frame(sim: F.KinState, ref: F.KinState) -> torch.Tensor:
    """A reference frame as the character sees it, in the character's heading frame: root
    offset (3), root rotation (tan-norm, 6), hinge angles (28), key bodies relative to the
    character's root (3K)."""
    hinv = R.yaw_quat(-R.heading(sim.root_quat))
    n, k = sim.root_pos.shape[0], ref.key_pos.shape[1]
    key = ref.key_pos - sim.root_pos[:, None]
    return torch.cat([R.quat_rotate(hinv, ref.root_pos - sim.root_pos),
                      R.tan_norm(R.quat_mul(hinv, ref.root_quat)), ref.joint_pos,
                      R.quat_rotate(hinv[:, None].expand(-1, k, -1), key).reshape(n, -1)], -1)


def frame_dim(layout: F.StateLayout = F.LAYOUT) -> int:
    s = layout.unpack(torch.zeros(1, layout.dim))
    s.root_quat[:, 0] = 1.0
    return relative_frame(s, s).shape[-1]


class ReferenceTracker:
    """Per-world anchors (ground shifts) and cycle counters of the tracked reference.

    `anchored(raw)` gives the anchored reference states;
    `reanchor` moves the anchors of worlds whose looping clip began a new cycle."""

    def __init__(self, library: MotionLibrary, num_envs: int, device: torch.device):
        self.library, self.device = library, device
        self.shift = torch.zeros(num_envs, 2, device=device)
        self.cycle = np.zeros(num_envs, dtype=np.int64)
        # centres of mass one control step ago (character; reference before anchoring), for
        # the reward's centre-of-mass velocities by finite differences
        self.prev_com = torch.zeros(num_envs, 3, device=device)
        self.prev_ref_com = torch.zeros(num_envs, 3, device=device)

    def _cycles(self, clips: np.ndarray, times: np.ndarray) -> np.ndarray:
        dur = self.library.durations[clips]
        return np.where(self.library.loops[clips], np.floor(times / dur), 0).astype(np.int64)

    def reset(self, ids: np.ndarray, clips: np.ndarray, times: np.ndarray) -> None:
        """Worlds `ids` start on their reference (RSI) or at its ground position and heading:
        no anchor."""
        t = torch.as_tensor(ids, device=self.device)
        self.shift[t] = 0.0
        self.cycle[ids] = self._cycles(clips, times)

    def start_com(self, ids: np.ndarray, com: torch.Tensor, raw_ref_com: torch.Tensor) -> None:
        """Worlds `ids` (re)started with these (len(ids), 3) centres of mass."""
        t = torch.as_tensor(ids, device=self.device)
        self.prev_com[t], self.prev_ref_com[t] = com, raw_ref_com

    def com_velocities(self, com: torch.Tensor, raw_ref_com: torch.Tensor, dt: float
                       ) -> tuple[torch.Tensor, torch.Tensor]:
        """Centre-of-mass velocities over the last step of the character and of the reference
        (from its raw positions: a re-anchoring shift is not a motion); the current centres
        become the previous ones."""
        vel = (com - self.prev_com) / dt
        ref_vel = (raw_ref_com - self.prev_ref_com) / dt
        self.prev_com, self.prev_ref_com = com.clone(), raw_ref_com.clone()
        return vel, ref_vel

    def anchored(self, raw: F.KinState, ids: np.ndarray | None = None) -> F.KinState:
        """`raw` reference states (of all worlds, or of worlds `ids`) under their anchors."""
        sel = slice(None) if ids is None else torch.as_tensor(ids, device=self.device)
        return shifted(raw, self.shift[sel])

    def reanchor(self, sim: F.KinState, raw: F.KinState, clips: np.ndarray,
                 times: np.ndarray) -> np.ndarray:
        """Re-anchor worlds that entered a new cycle at `times` so that the reference root's
        ground position there equals the character's (heading kept); returns their ids."""
        now = self._cycles(clips, times)
        ids = np.nonzero(now > self.cycle)[0]
        self.cycle = np.maximum(self.cycle, now)
        if len(ids):
            t = torch.as_tensor(ids, device=self.device)
            self.shift[t] = sim.root_pos[t, :2] - raw.root_pos[t, :2]
        return ids

    def state_dict(self) -> dict[str, torch.Tensor]:
        return {"shift": self.shift.clone(),
                "cycle": torch.from_numpy(self.cycle.copy()), "prev_com": self.prev_com.clone(),
                "prev_ref_com": self.prev_ref_com.clone()}

    def load_state_dict(self, state: dict[str, torch.Tensor]) -> None:
        if "yaw" in state:
            raise ValueError("the checkpoint's tracking state turned its reference to the "
                             "character's heading every cycle (before issue 12's fix): retrain")
        self.shift = state["shift"].clone().to(self.device)
        self.cycle = state["cycle"].numpy().copy()
        if "prev_com" not in state:
            raise ValueError("the checkpoint's tracking state predates the centre-of-mass "
                             "velocity term (retrain: its reward differs)")
        self.prev_com = state["prev_com"].clone().to(self.device)
        self.prev_ref_com = state["prev_ref_com"].clone().to(self.device)


def phase_features(library: MotionLibrary, clips: np.ndarray, times: np.ndarray,
                   device: torch.device) -> torch.Tensor:
    """(sin, cos) of the clip phase 2 pi t / duration."""
    phase = torch.as_tensor(2 * np.pi * times / library.durations[clips], dtype=torch.float32)
    return torch.stack([torch.sin(phase), torch.cos(phase)], -1).to(device)


class Tracking:
    """The Tracking baseline's part of an env, composed into `ImitationEnv` as its task is:
    the re-anchored reference of each world, what the policy observes of it, DeepMimic's
    imitation reward, and its terminations. `reference(clips, times)` gives reference
    states with body positions (the env's `reference_state`); `masses` (15,) weigh the
    centres of mass."""

    enabled = True

    def __init__(self, frames: int, termination_m: float, library: MotionLibrary,
                 num_envs: int, device: torch.device, masses: torch.Tensor, dt: float,
                 reference) -> None:
        self.frames, self.termination_m, self.dt = frames, termination_m, dt
        self.library, self.device, self._masses = library, device, masses
        self._reference = reference
        self.tracker = ReferenceTracker(library, num_envs, device)
        self.obs_dim = 2 + frames * frame_dim()

    def _com(self, bodies: np.ndarray | torch.Tensor) -> torch.Tensor:
        """Centres of mass of (N, 15, 3) body positions (float32, on the env's device)."""
        if isinstance(bodies, np.ndarray):  # a copy: the backend's arrays are read-only views
            bodies = torch.from_numpy(bodies.astype(np.float32))
        return centre_of_mass(bodies.to(self.device, torch.float32), self._masses)

    def _raw(self, clips: np.ndarray, times: np.ndarray) -> tuple[F.KinState, torch.Tensor]:
        """Every world's reference state and (N, 15, 3) body positions, before anchoring."""
        s = self._reference(clips, times)
        body = torch.as_tensor(s["body_pos"], dtype=torch.float32, device=self.device)
        return F.KinState.from_motion_state(s, self.device), body

    def observation(self, state: F.KinState, clips: np.ndarray, now: np.ndarray,
                    ids: np.ndarray | None = None) -> torch.Tensor:
        """The phase and the next `frames` reference frames in the character's heading frame;
        `ids`: `state`, `clips` and `now` are those worlds' only."""
        parts = [phase_features(self.library, clips, now, self.device)]
        for i in range(1, self.frames + 1):
            parts.append(relative_frame(state, self.tracker.anchored(
                self._raw(clips, now + i * self.dt)[0], ids)))
        return torch.cat(parts, dim=-1)

    def reset(self, ids: np.ndarray, clips: np.ndarray, times: np.ndarray) -> None:
        self.tracker.reset(ids, clips, times)

    def started(self, ids: np.ndarray, sim_bodies: np.ndarray, ref_bodies: np.ndarray) -> None:
        """Worlds `ids` were set to their start states (body positions of the character and of
        its reference): the centre-of-mass velocities start from there."""
        self.tracker.start_com(ids, self._com(sim_bodies), self._com(ref_bodies))

    def step(self, state: F.KinState, sim_bodies: np.ndarray, clips: np.ndarray,
             now: np.ndarray) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """After a control step: the imitation reward (N,), the worlds that fell off their
        reference (a hand or foot farther than `termination_m`) and the differences (N, D)
        of the reference's and the character's `differential_features` (ADD's input); then
        re-anchors."""
        raw_ref, raw_bodies = self._raw(clips, now)
        ref = self.tracker.anchored(raw_ref)
        com_vel, ref_com_vel = self.tracker.com_velocities(
            self._com(sim_bodies), self._com(raw_bodies), self.dt)
        reward = tracking_reward(state, ref, com_vel, ref_com_vel)
        off = torch.zeros(len(clips), dtype=torch.bool, device=self.device)
        if self.termination_m > 0:
            off = (state.key_pos - ref.key_pos).norm(dim=-1).amax(-1) > self.termination_m
        delta = F.differential_features(ref) - F.differential_features(state)
        self.tracker.reanchor(state, raw_ref, clips, now)
        return reward, off, delta

    def ended(self, clips: np.ndarray, now: np.ndarray) -> torch.Tensor:
        """Worlds whose non-looping clip has ended: a tracked reference ends the episode."""
        done = ~self.library.loops[clips] & (now >= self.library.durations[clips])
        return torch.as_tensor(done, device=self.device)

    def state_dict(self) -> dict[str, torch.Tensor]:
        return self.tracker.state_dict()

    def load_state_dict(self, state: dict[str, torch.Tensor]) -> None:
        self.tracker.load_state_dict(state)
