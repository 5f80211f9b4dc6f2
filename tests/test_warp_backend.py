"""The MuJoCo Warp backend against the CPU backend: the same env, initial states and actions
through both. Runs on warp's CPU device where there is no GPU (its first compile takes minutes
on 2 cores; warp caches the kernels in ~/.cache/warp). Skipped without the gpu extra."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

pytest.importorskip("mujoco_warp", reason="the warp backend needs pip install 'motionprior[gpu]'")

from motionprior.env.imitation import EnvConfig, ImitationEnv  # noqa: E402
from motionprior.sim.warp_backend import contact_budget  # noqa: E402
from motionprior.train.data import build_library  # noqa: E402

STEPS = 15  # policy steps (0.5 s, 60 physics substeps)
TOL_M = 1e-4  # largest body-position difference allowed (float32 against float64; 1.3e-5
# measured over these 15 steps)


@pytest.fixture(scope="module")
def library():
    return build_library("walk")


def test_warp_matches_cpu_for_the_same_states_and_actions(library) -> None:
    cfg = EnvConfig(num_envs=4, rsi_prob=1.0, early_termination=False, episode_s=60.0)
    envs = [ImitationEnv(replace(cfg, backend=b), library, seed=5) for b in ("cpu", "warp")]
    obs = [e.reset() for e in envs]
    torch.testing.assert_close(obs[1], obs[0], atol=1e-4, rtol=0)  # same start, float32
    start = envs[0].backend.state().xpos.copy()
    g = torch.Generator().manual_seed(0)
    worst = []
    for _ in range(STEPS):
        a = 0.5 * (2 * torch.rand(cfg.num_envs, envs[0].num_actions, generator=g) - 1)
        out = [e.step(a) for e in envs]
        bodies = [o[4]["body_pos"] for o in out]
        worst.append(float(np.abs(bodies[1] - bodies[0]).max()))
        assert not out[1][4]["bad_states"]
        torch.testing.assert_close(out[1][0], out[0][0], atol=1e-3, rtol=0)  # observations
        # the ground-contact sensors (early termination) agree
        np.testing.assert_array_equal(envs[1].backend.state().ground_contact > 0,
                                      envs[0].backend.state().ground_contact > 0)
    print("largest body-position difference per step (m):", [f"{w:.1e}" for w in worst])
    assert max(worst) < TOL_M, worst
    # the worlds moved far more than the tolerance: a backend that froze would fail above
    assert np.abs(envs[0].backend.state().xpos - start).max() > 20 * TOL_M


def test_contact_budget_counts_floor_contacts_and_limits() -> None:
    from motionprior.characters.humanoid28 import build_model

    model = build_model()
    ncon, njmax = contact_budget(model)
    assert ncon == 2 * (model.ngeom - 1)  # every geom but the floor, two contacts each
    assert njmax == 4 * ncon + int(model.jnt_limited.sum())  # condim 3 pyramidal: 4 rows
