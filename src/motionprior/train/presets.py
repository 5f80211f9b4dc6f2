"""Named starting configurations (`motionprior train --preset NAME`)."""

from __future__ import annotations

from dataclasses import replace
from typing import Literal, get_args

from motionprior.amp.weighting import WeightingConfig
from motionprior.env.imitation import EnvConfig
from motionprior.env.tasks import TaskConfig
from motionprior.train.config import TrainConfig

Preset = Literal["walk", "walk-ship", "walk-heading", "walk-tracking", "walk-hierarchical",
                 "walk-heading-adaptive", "walk-heading-normadv", "walk-heading-hierarchical",
                 "walk-heading-adaptive-hierarchical"]
PRESETS: tuple[str, ...] = get_args(Preset)


def preset_config(name: str) -> TrainConfig:
    """The named starting configuration; every field stays overridable on the CLI."""
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; choose from {', '.join(PRESETS)}")
    if name == "walk-ship":
        # the shipped checkpoints/walk: `walk` with a fixed sample budget and selection
        # evaluations long enough (20 s) to see falls, on seeds disjoint from `eval`'s
        return replace(preset_config("walk"), max_samples=16_000_000, eval_every=25,
                       eval_episodes=16, eval_seconds=20.0)
    heading = "heading" in name
    cfg = TrainConfig(
        motion="walk",
        reward="tracking" if name == "walk-tracking" else "amp",
        variant="hierarchical" if "hierarchical" in name else "amp",
        env=EnvConfig(task=TaskConfig(name="heading" if heading else "none")),
        weighting=WeightingConfig(
            rule="adaptive" if "adaptive" in name else "normadv" if "normadv" in name
            else "fixed",
            w_task=0.5 if heading else 0.0, w_style=0.5 if heading else 1.0),
    )
    if "adaptive" in name:  # (1-a) w_G r_G + a w_S r_S at a=0.5 matches the fixed 0.5/0.5
        cfg = replace(cfg, weighting=replace(cfg.weighting, w_task=1.0, w_style=1.0))
    if name == "walk-tracking":
        # DeepMimic: every episode starts on the reference (reference state initialisation),
        # discount 0.95; half the default exploration noise, toward DeepMimic's fixed 0.05
        cfg = replace(cfg, weighting=WeightingConfig(rule="fixed", w_task=0.0, w_style=1.0),
                      env=replace(cfg.env, rsi_prob=1.0),
                      ppo=replace(cfg.ppo, gamma=0.95, init_std=0.1))
    return cfg
