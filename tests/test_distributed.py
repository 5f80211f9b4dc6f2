"""Data-parallel training on 2 CPU ranks (gloo): the same update as one process over the same
samples, and a torchrun run that trains, checkpoints and resumes."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch
import torch.distributed as dist
import torch.multiprocessing as mp

from motionprior.amp.discriminator import DiscriminatorConfig
from motionprior.amp.prior import StyleTerm
from motionprior.rl.ppo import PPO, PPOConfig

T, N, OBS, ACT, DISC_IN = 6, 8, 5, 3, 7  # rollout steps, worlds per rank, sizes
CFG = PPOConfig(num_minibatches=1, num_epochs=3, actor_hidden=(16,), critic_hidden=(16,),
                desired_kl=0.001)  # a KL target small enough that the learning rate moves


def _batch() -> dict[str, torch.Tensor]:
    """A fixed synthetic rollout of 2 * N worlds (the same on every process)."""
    g = torch.Generator().manual_seed(7)
    shape = (T, 2 * N)
    return {"obs": torch.randn(*shape, OBS, generator=g) * 2 + 1,
            "actions": torch.randn(*shape, ACT, generator=g),
            "log_probs": torch.randn(*shape, generator=g) - 2,
            "values": torch.randn(*shape, 1, generator=g),
            "mus": torch.randn(*shape, ACT, generator=g) * 0.1,
            "rewards": torch.rand(*shape, generator=g),
            "dones": (torch.rand(*shape, generator=g) < 0.1).float(),
            "last_obs": torch.randn(2 * N, OBS, generator=g),
            "data": torch.randn(4 * N, DISC_IN, generator=g) + 0.5,
            "policy": torch.randn(4 * N, DISC_IN, generator=g)}


def _learn(columns: slice) -> dict[str, torch.Tensor]:
    """One PPO update and two discriminator steps on the batch's worlds `columns`; returns
    every parameter and buffer afterwards."""
    torch.manual_seed(0)
    b = _batch()
    n = columns.stop - columns.start
    ppo = PPO(CFG, OBS, ACT, n, T, "cpu", torch.Generator().manual_seed(1))
    for t in range(T):
        ppo.storage.add(b["obs"][t, columns], b["actions"][t, columns],
                        b["log_probs"][t, columns], b["values"][t, columns],
                        b["mus"][t, columns], b["rewards"][t, columns], torch.zeros(n),
                        b["dones"][t, columns])
    ppo.compute_returns(b["last_obs"][columns])
    stats = ppo.update()
    term = StyleTerm.build("d", DISC_IN, 1.0, DiscriminatorConfig(hidden=(16,)))
    rows = slice(2 * columns.start, 2 * columns.stop)  # the same share of the disc batch
    for _ in range(2):
        term.step(b["data"][rows], b["policy"][rows])
    out = {f"ppo.{k}": v.clone() for k, v in ppo.policy.state_dict().items()}
    out.update({f"disc.{k}": v.clone() for k, v in term.disc.state_dict().items()})
    out["lr"] = torch.tensor(stats["lr"])
    return out


def _rank(rank: int, init: str, out: str) -> None:
    torch.set_num_threads(1)
    dist.init_process_group("gloo", init_method=init, rank=rank, world_size=2)
    try:
        result = _learn(slice(rank * N, (rank + 1) * N))
        if rank == 0:
            torch.save(result, out)
        # leave together: a rank tearing its group down while the other still uses it made
        # gloo abort the process once in several CI runs ("terminate called without an
        # active exception")
        dist.barrier()
    finally:
        dist.destroy_process_group()


def test_two_ranks_update_like_one_process_over_the_same_samples(tmp_path: Path) -> None:
    single = _learn(slice(0, 2 * N))
    out = tmp_path / "rank0.pt"
    mp.spawn(_rank, args=(f"file://{tmp_path / 'rendezvous'}", str(out)), nprocs=2)
    two = torch.load(out, weights_only=True)
    assert two.keys() == single.keys()
    lone_half = _learn(slice(0, N))  # what rank 0 alone would have learnt: a real difference
    moved = 0
    for k, v in single.items():
        torch.testing.assert_close(two[k], v, atol=1e-5, rtol=1e-5, msg=k)
        if v.is_floating_point() and not torch.allclose(lone_half[k], v, atol=1e-4):
            moved += 1
    # the obs normaliser, the discriminator's input normaliser and most weights differ from
    # what a single rank's half gives: the sync is what makes them match
    for k in ("ppo.obs_norm.mean", "ppo.obs_norm.var", "disc.norm.mean"):
        assert not torch.allclose(lone_half[k], single[k]), k
    assert moved > len(single) // 2
    assert float(single["lr"]) != CFG.learning_rate  # the schedule adapted it


def _torchrun(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, "-m", "torch.distributed.run", "--standalone",
                           "--nproc-per-node", "2", "-m", "motionprior", "train", *args],
                          capture_output=True, text=True, timeout=600, cwd=cwd, env=env)


@pytest.mark.skipif(shutil.which("git") is None, reason="provenance needs git")
def test_two_rank_run_trains_checkpoints_and_resumes(tmp_path: Path) -> None:
    run = tmp_path / "run"
    common = ["--env.num-envs", "8", "--num-steps", "8", "--eval-every", "2",
              "--eval-episodes", "2", "--eval-seconds", "1", "--checkpoint-every", "2",
              "--disc.batch-size", "32", "--no-progress"]
    p = _torchrun("--preset", "walk", "--max-samples", "256", "--out", str(run), *common,
                  cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    assert p.stdout.count("run folder:") == 1 and "ranks: 2" in p.stdout  # rank 0 alone
    state = torch.load(run / "last.pt", weights_only=True)
    assert state["world_size"] == 2 and len(state["ranks"]) == 1
    assert state["trainer"]["samples"] == 256  # 2 ranks x 8 worlds x 8 steps x 2 iterations
    # the ranks ran different worlds with the same learner
    assert not torch.equal(state["trainer"]["obs"], state["ranks"][0]["obs"])
    policy0 = state["trainer"]["ppo"]["policy"]
    for k, v in state["ranks"][0]["ppo"]["policy"].items():
        assert torch.equal(v, policy0[k]), k
    seg = json.loads((run / "provenance.json").read_text())["segments"]
    assert seg[-1]["world_size"] == 2 and seg[-1]["backend"] == "gloo"
    lines = (run / "metrics.jsonl").read_text().splitlines()
    assert [json.loads(x)["iteration"] for x in lines] == [1, 2]  # one writer
    p = _torchrun("--resume", str(run), "--override", "max_samples=512", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    state = torch.load(run / "last.pt", weights_only=True)
    assert state["trainer"]["samples"] == 512 and state["trainer"]["iteration"] == 4
    seg = json.loads((run / "provenance.json").read_text())["segments"]
    assert len(seg) == 2 and seg[1]["start_iteration"] == 2
    assert [json.loads(x)["iteration"] for x in (run / "metrics.jsonl").read_text()
            .splitlines()] == [1, 2, 3, 4]
    # a one-process resume of a 2-rank run is refused in one line
    p = subprocess.run([sys.executable, "-m", "motionprior", "train", "--resume", str(run),
                        "--override", "max_samples=1024"], capture_output=True, text=True,
                       timeout=300, cwd=tmp_path)
    assert p.returncode == 2 and "2 rank(s)" in p.stderr and "Traceback" not in p.stderr
