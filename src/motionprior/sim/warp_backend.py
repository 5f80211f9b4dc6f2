"""N worlds on MuJoCo Warp (`mujoco_warp`), MuJoCo's GPU implementation: the `warp` backend.

Optional (`pip install motionprior[gpu]`) and imported only when selected. The same generated
MJCF as the CPU backend. State is read through zero-copy torch views of warp's arrays; on a CUDA
device the policy step's substeps are captured once as a CUDA graph and replayed with one
launch. Contact and constraint buffers are sized from the model (every body on the floor at
once), not from mujoco_warp's generous defaults, which cost time in every solver kernel.

mujoco_warp computes in float32 (the CPU backend in float64) and reports no divergence
warnings: a world whose state is not finite counts as diverged, and the env resets it, as it
does a world MuJoCo C reset.
"""

from __future__ import annotations

import contextlib

import mujoco
import numpy as np
import torch

from motionprior.sim.backend import SimState


def contact_budget(model: mujoco.MjModel) -> tuple[int, int]:
    """(nconmax, njmax) per world: two contacts for every geom touching the floor at once (a
    capsule lying on a plane makes two), each with its pyramidal friction rows, plus one row
    per limited joint."""
    floor = [g for g in range(model.ngeom) if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE]
    ncon = 2 * (model.ngeom - len(floor))
    rows_per_contact = max(1, 2 * (int(model.geom_condim.max()) - 1))
    njmax = ncon * rows_per_contact + int(model.jnt_limited.sum())
    return ncon, njmax


class WarpBackend:
    """The `Backend` surface (numpy in and out, as the env expects) over mujoco_warp arrays."""

    def __init__(self, model: mujoco.MjModel, num_envs: int, substeps: int,
                 device: str | None = None):
        import mujoco_warp as mjw
        import warp as wp

        self._wp, self._mjw = wp, mjw
        wp.init()
        self.device = wp.get_device(device)
        self.model = model
        self.num_envs = num_envs
        self.substeps = substeps
        nconmax, njmax = contact_budget(model)
        with wp.ScopedDevice(self.device):
            self.m = mjw.put_model(model)
            self.d = mjw.make_data(model, nworld=num_envs, nconmax=nconmax, njmax=njmax)
        view = wp.to_torch
        d = self.d
        self._qpos, self._qvel, self._ctrl = view(d.qpos), view(d.qvel), view(d.ctrl)
        self._xpos, self._sensor = view(d.xpos), view(d.sensordata)
        self._warm, self._time = view(d.qacc_warmstart), view(d.time)
        self._tdev = self._qpos.device
        # on a GPU warp launches on torch's current stream, so that the torch writes into the
        # shared arrays (ctrl, resets) are ordered before the kernels that read them
        self._stream = (wp.stream_from_torch(torch.cuda.current_stream(self._tdev))
                        if self.device.is_cuda else None)
        self._graph = None
        self._diverged = np.zeros(num_envs, dtype=bool)
        self.set_state(np.arange(num_envs), np.tile(model.qpos0, (num_envs, 1)),
                       np.zeros((num_envs, model.nv)))

    def _rows(self, ids: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(ids, dtype=torch.long, device=self._tdev)

    def _put(self, x: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(np.asarray(x), dtype=torch.float32, device=self._tdev)

    def _launching(self) -> contextlib.ExitStack:
        stack = contextlib.ExitStack()
        stack.enter_context(self._wp.ScopedDevice(self.device))
        if self._stream is not None:
            stack.enter_context(self._wp.ScopedStream(self._stream))
        return stack

    def _forward(self) -> None:
        with self._launching():
            self._mjw.forward(self.m, self.d)

    def set_state(self, ids: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        if len(ids) == 0:
            return
        rows = self._rows(ids)
        self._qpos[rows] = self._put(qpos)
        self._qvel[rows] = self._put(qvel)
        self._ctrl[rows] = self._put(qpos[:, 7:])  # hold the new pose until the next action
        self._warm[rows] = 0.0
        self._time[rows] = 0.0
        self._forward()  # positions and contacts of the new state (others are unchanged)
        self._diverged[ids] = False

    def _substeps(self) -> None:
        wp = self._wp
        with self._launching():
            if self._graph is not None:
                wp.capture_launch(self._graph)
                return
            if self.device.is_cuda and wp.is_mempool_enabled(self.device):
                with wp.ScopedCapture() as capture:  # one launch per policy step from now on
                    self._launches()
                self._graph = capture.graph
                wp.capture_launch(self._graph)
                return
            self._launches()

    def _launches(self) -> None:
        mjw = self._mjw
        for _ in range(self.substeps):
            mjw.step(self.m, self.d)
        # a step leaves positions and sensors of the state before its integration (as mj_step
        # does); the CPU backend's stage POS recomputes them for the new state, and so do we
        mjw.fwd_position(self.m, self.d)
        mjw.sensor_pos(self.m, self.d)

    def step(self, targets: np.ndarray) -> None:
        self._ctrl[:] = self._put(targets)
        self._substeps()
        finite = torch.isfinite(self._qpos).all(1) & torch.isfinite(self._qvel).all(1)
        self._diverged = (~finite).cpu().numpy()

    def physics_only_step(self, targets: np.ndarray) -> None:
        """The same launches with the same targets and no other Python work (benchmarks)."""
        self._ctrl[:] = self._put(targets)
        self._substeps()
        if self.device.is_cuda:
            torch.cuda.synchronize(self._tdev)

    def get_rows(self) -> dict[str, np.ndarray]:
        """Everything the next step depends on, for exact checkpoint/resume (float64 copies)."""
        return {k: v.double().cpu().numpy() for k, v in (
            ("qpos", self._qpos), ("qvel", self._qvel), ("ctrl", self._ctrl),
            ("qacc_warmstart", self._warm), ("time", self._time))}

    def set_rows(self, rows: dict[str, np.ndarray]) -> None:
        for k, v in (("qpos", self._qpos), ("qvel", self._qvel), ("ctrl", self._ctrl),
                     ("qacc_warmstart", self._warm), ("time", self._time)):
            v[:] = self._put(rows[k])
        self._forward()

    def state(self) -> SimState:
        """float64 numpy copies (the env's boundary is numpy; on a GPU this is the one
        device-to-host transfer of a step)."""
        host = [t.double().cpu().numpy() for t in (self._qpos, self._qvel, self._xpos,
                                                   self._sensor)]
        return SimState(host[0], host[1], host[2][:, 1:], host[3], self._diverged)
