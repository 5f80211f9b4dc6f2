"""The simulation boundary: reset worlds, set PD targets, step, read state.

Env, RL and AMP code only talk to this small surface: `CpuBackend` (mujoco.batch) and
`WarpBackend` (MuJoCo Warp, `sim/warp_backend.py`) sit behind it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import mujoco
import mujoco.batch
import numpy as np


@dataclass
class SimState:
    """Views of the batch's state after a step (numpy float64; do not keep across steps)."""

    qpos: np.ndarray  # (N, nq)
    qvel: np.ndarray  # (N, nv)
    xpos: np.ndarray  # (N, nbody, 3), world body excluded
    ground_contact: np.ndarray  # (N, nsensor) >0 where a non-foot body touches the floor
    diverged: np.ndarray  # (N,) bool: MuJoCo reset the world for a bad state in the last step


class Backend(Protocol):
    num_envs: int

    def set_state(self, ids: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None: ...

    def step(self, targets: np.ndarray) -> None: ...

    def state(self) -> SimState: ...

    def get_rows(self) -> dict[str, np.ndarray]: ...

    def set_rows(self, rows: dict[str, np.ndarray]) -> None: ...


# MuJoCo resets a world whose qpos, qvel or qacc blows up to the model defaults and only counts
# a warning, so a diverged world would otherwise reappear standing at the origin unnoticed.
_DIVERGENCE_WARNINGS = [int(w) for w in (mujoco.mjtWarning.mjWARN_BADQPOS,
                                         mujoco.mjtWarning.mjWARN_BADQVEL,
                                         mujoco.mjtWarning.mjWARN_BADQACC)]


class CpuBackend:
    """N worlds on `mujoco.batch.Batch`; all substeps of a policy step run inside one C call."""

    def __init__(self, model: mujoco.MjModel, num_envs: int, substeps: int, nthread: int = 0):
        self.model = model
        self.num_envs = num_envs
        self.substeps = substeps
        self.batch = mujoco.batch.Batch(model, nsim=num_envs, nthread=nthread)
        b = self.batch
        self._qpos, self._qvel, self._ctrl = b.bind("qpos"), b.bind("qvel"), b.bind("ctrl")
        self._xpos, self._sensor = b.bind("xpos"), b.bind("sensordata")
        self._warm, self._time = b.bind("qacc_warmstart"), b.bind("time")
        b.reset()
        self._warn_seen = self._divergence_warnings()
        self._diverged = np.zeros(num_envs, dtype=bool)

    def _divergence_warnings(self) -> np.ndarray:
        return self.batch.warning[:, _DIVERGENCE_WARNINGS, 1].sum(1)  # (lastinfo, number)

    def set_state(self, ids: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        if len(ids) == 0:
            return
        self.batch.reset(ids, stage=mujoco.mjtStage.mjSTAGE_NONE)
        self._qpos[ids] = qpos
        self._qvel[ids] = qvel
        self._ctrl[ids] = qpos[:, 7:]  # hold the new pose until the next action arrives
        # positions and contacts of the new state for the first observation
        self.batch.forward(ids, stage=mujoco.mjtStage.mjSTAGE_ACC)
        # reset zeroes the worlds' counters; a bad state written here counts at the next step
        self._warn_seen[ids] = 0
        self._diverged[ids] = False

    def step(self, targets: np.ndarray) -> None:
        self._ctrl[:] = targets
        # stage POS: body positions describe the new state, as the observation needs
        self.batch.step(nstep=self.substeps, stage=mujoco.mjtStage.mjSTAGE_POS)
        count = self._divergence_warnings()
        self._diverged = count != self._warn_seen
        self._warn_seen = count

    def physics_only_step(self, targets: np.ndarray) -> None:
        """The same C call with the same targets and no other Python work (benchmarks)."""
        self._ctrl[:] = targets
        self.batch.step(nstep=self.substeps, stage=mujoco.mjtStage.mjSTAGE_POS)

    def get_rows(self) -> dict[str, np.ndarray]:
        """Everything the next step depends on, for exact checkpoint/resume."""
        return {"qpos": self._qpos.copy(), "qvel": self._qvel.copy(), "ctrl": self._ctrl.copy(),
                "qacc_warmstart": self._warm.copy(), "time": self._time.copy()}

    def set_rows(self, rows: dict[str, np.ndarray]) -> None:
        self._qpos[:], self._qvel[:], self._ctrl[:] = rows["qpos"], rows["qvel"], rows["ctrl"]
        self._warm[:], self._time[:] = rows["qacc_warmstart"], rows["time"]
        # the counters are left as they were: a bad row MuJoCo resets here counts at next step
        self.batch.forward(stage=mujoco.mjtStage.mjSTAGE_POS)

    def state(self) -> SimState:
        return SimState(self._qpos, self._qvel, self._xpos[:, 1:], self._sensor, self._diverged)


def make_backend(name: str, model: mujoco.MjModel, num_envs: int, substeps: int,
                 nthread: int) -> Backend:
    """'cpu': `CpuBackend`; 'warp': `WarpBackend` (imported only here: an optional extra)."""
    if name == "cpu":
        return CpuBackend(model, num_envs, substeps, nthread)
    if name == "warp":
        try:
            from motionprior.sim.warp_backend import WarpBackend
        except ImportError as e:
            raise ValueError(f"the warp backend needs mujoco_warp ({e.name} is not installed):"
                             " pip install 'motionprior[gpu]'") from None
        return WarpBackend(model, num_envs, substeps)
    raise ValueError(f"unknown backend {name!r}; choose cpu or warp")
