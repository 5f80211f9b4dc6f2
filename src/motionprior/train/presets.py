"""Named starting configurations (`motionprior train --preset NAME`), as a table: each name
with a one-line description and the function that builds it."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from motionprior.amp.weighting import WeightingConfig
from motionprior.env.imitation import EnvConfig
from motionprior.env.tasks import TaskConfig
from motionprior.train.config import TrainConfig


def _amp(task: bool, variant: str = "amp", rule: str = "fixed") -> TrainConfig:
    """AMP on the DeepMimic walk; `task`: with the target-heading task, weighted 0.5 / 0.5
    (adaptive: (1-a) w_G r_G + a w_S r_S at a = 0.5 with w = 1 gives the same 0.5 / 0.5)."""
    w_task, w_style = (1.0, 1.0) if rule == "adaptive" else (0.5, 0.5) if task else (0.0, 1.0)
    return TrainConfig(motion="walk", reward="amp", variant=variant,
                       env=EnvConfig(task=TaskConfig(name="heading" if task else "none")),
                       weighting=WeightingConfig(rule=rule, w_task=w_task, w_style=w_style))


WALK_SAMPLES = 5_000_000
"""`walk`'s budget: with reference-state resets and std 0.1 plain AMP first reached 0.05 m
(heading frame) with no falls at 2.4-3.8M samples (results/efficiency, 3 seeds; the old
defaults took 7.2-9.8M in world axes); the default 2M stops before it stands."""


def _ship() -> TrainConfig:
    # the shipped checkpoints/walk: `walk` with a fixed sample budget and selection
    # evaluations long enough (20 s) to see falls, on seeds disjoint from `eval`'s
    return replace(_amp(False), max_samples=16_000_000, eval_every=25, eval_episodes=16,
                   eval_seconds=20.0)


def _tracking() -> TrainConfig:
    # DeepMimic: every episode starts on the reference (reference state initialisation),
    # discount 0.95; half the default exploration noise, toward DeepMimic's fixed 0.05
    cfg = TrainConfig(motion="walk", reward="tracking")
    return replace(cfg, weighting=WeightingConfig(rule="fixed", w_task=0.0, w_style=1.0),
                   env=replace(cfg.env, rsi_prob=1.0),
                   ppo=replace(cfg.ppo, gamma=0.95, init_std=0.1))


def _add() -> TrainConfig:
    # the tracking baseline's env, PPO and budget; only the reward differs (amp.differential)
    cfg = _tracking()
    return replace(cfg, reward="add", disc=replace(cfg.disc, grad_penalty=1.0))


PRESETS: dict[str, tuple[str, Callable[[], TrainConfig]]] = {
    "walk": ("AMP, pure style on the DeepMimic walk, 5M samples (about 20 min on 2 CPU "
             "cores): the budget where the repo's walks stopped falling and reached 0.05 m",
             lambda: replace(_amp(False), max_samples=WALK_SAMPLES)),
    "walk-ship": ("the shipped checkpoint's: walk, 16M samples, 20 s selection evaluations",
                  _ship),
    "walk-heading": ("AMP with the target-heading task (w_G = w_S = 0.5)", lambda: _amp(True)),
    "walk-tracking": ("DeepMimic-style tracking baseline (no discriminator)", _tracking),
    "walk-add": ("ADD: the tracking baseline's reference, its differences scored by an "
                 "adversarial differential discriminator", _add),
    "walk-hierarchical": ("Hierarchical AMP (local + global discriminators), pure style",
                          lambda: _amp(False, "hierarchical")),
    "walk-heading-adaptive": ("Adaptive AMP: task/style weight alpha from relative losses",
                              lambda: _amp(True, rule="adaptive")),
    "walk-heading-normadv": ("normalised advantages per objective (CompositeMotion)",
                             lambda: _amp(True, rule="normadv")),
    "walk-heading-hierarchical": ("Hierarchical AMP with the heading task",
                                  lambda: _amp(True, "hierarchical")),
    "walk-heading-adaptive-hierarchical": ("Adaptive and Hierarchical AMP together",
                                           lambda: _amp(True, "hierarchical", "adaptive")),
}


def preset_config(name: str) -> TrainConfig:
    """The named starting configuration; every field stays overridable on the CLI."""
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; choose from {', '.join(PRESETS)}")
    return PRESETS[name][1]()


def presets_help() -> str:
    """The presets, one per line, for `train --help`."""
    return "\n".join(f"  {name}: {text}" for name, (text, _) in PRESETS.items())
