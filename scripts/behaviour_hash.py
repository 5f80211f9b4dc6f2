"""Fixed-seed 3-iteration trainings -> a hash of every parameter and buffer (behaviour check).

    python scripts/behaviour_hash.py

Prints one line per configuration (plain AMP; hierarchical + adaptive on the heading task;
tracking; ADD): a refactor that claims no change of behaviour must leave every hash as it was.
Recorded before issue 10's refactor (commit 4af625d) and after it: c0da4a47eb9f4472,
c3cf43f2e36bae82, 2d46f3b317a14483. Issue 12 kept the first (PPO's reward channels are
bit-identical for one channel) and changed the other two by design (the relative-loss
adaptive rule; the re-anchored DeepMimic tracking): a84326a74e98810e, 1c9c057b986a1ed4.
The tracking reward then moved from the DeepMimic paper's equations to its code's
(env/rewards.py): 8e7a2d10b781f95d; and its reference stopped turning to the character's
heading at each cycle (issue 12, DeepMimic's sync_char_root_rot false): 4f065c3034ae840e.
Distributed training (issue 15) left all three unchanged on one process, and so did issue
31's exact speed-ups and issue 32's ADD code. Issue 31's new defaults (reference-state resets
only, initial std 0.1) changed all three by design: eafb5a5be014470c, 4a348a0204752c41,
ceae9d3b1460bbd9; ADD (issue 32, the fourth line) starts at 67ce5af8c0d71c63.
The hashes depend on the CPU's floating-point kernels: those above are from Intel Xeon
machines; on an AMD EPYC machine (2026-12-23) the same code (12aef2a, and 880fb5e with either
OpenMP wait policy) gives f69d882b71fd7539, 60444cfacaad348d, 588962784037bce6,
adde4d60c28efa2d. Compare hashes from one machine only.
"""

from __future__ import annotations

import hashlib

from motionprior.amp.weighting import WeightingConfig
from motionprior.env.imitation import EnvConfig
from motionprior.env.tasks import TaskConfig
from motionprior.train.config import TrainConfig
from motionprior.train.data import build_library
from motionprior.train.trainer import Trainer


def run(variant: str, task: str, rule: str, reward: str = "amp") -> tuple[str, float]:
    heading = task != "none"
    cfg = TrainConfig(motion="walk", reward=reward, variant=variant, num_steps=8, seed=3,
                      torch_threads=1,
                      env=EnvConfig(num_envs=32, nthread=1, task=TaskConfig(name=task)),
                      weighting=WeightingConfig(rule=rule, w_task=0.5 if heading else 0.0,
                                                w_style=0.5 if heading else 1.0))
    trainer = Trainer(cfg, build_library("walk"))
    for _ in range(3):
        metrics = trainer.iterate()
    h = hashlib.sha256()
    modules = [trainer.ppo.policy] + ([t.disc for t in trainer.prior.terms]
                                      if trainer.prior else [])
    for module in modules:
        for k, v in module.state_dict().items():
            h.update(k.encode())
            h.update(v.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()[:16], metrics["reward/total"]


if __name__ == "__main__":
    for args in [("amp", "none", "fixed"), ("hierarchical", "heading", "adaptive"),
                 ("amp", "none", "fixed", "tracking"), ("amp", "none", "fixed", "add")]:
        print(*args, *run(*args))
