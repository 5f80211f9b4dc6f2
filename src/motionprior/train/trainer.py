"""The training loop: PPO on `ImitationEnv`, with an adversarial motion prior as an addition.

One iteration: roll out `num_steps` in every world; score all transitions with the
discriminators in one batch; mix style and task rewards with the weighting strategy; PPO update;
discriminator update from the replay buffer and motion-library windows; weighting update.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import torch
from torch.optim.swa_utils import AveragedModel, get_ema_multi_avg_fn

from motionprior.amp.demo import data_windows
from motionprior.amp.differential import group_sensitivity, zero_data
from motionprior.amp.inputs import StyleInput, hierarchical, plain_amp, rollout_inputs
from motionprior.amp.prior import AdversarialPrior, StyleTerm
from motionprior.amp.weighting import Weighting, make_weighting
from motionprior.env.features import differential_features, differential_groups, feature_dim
from motionprior.env.imitation import EnvConfig, ImitationEnv, usable_cores
from motionprior.env.tasks import task_has_reward
from motionprior.motion.library import MotionLibrary
from motionprior.nn import distributed
from motionprior.rl.ppo import PPO
from motionprior.train.config import TrainConfig


def style_inputs(cfg: TrainConfig) -> list[StyleInput]:
    if cfg.variant == "hierarchical":
        return hierarchical(cfg.global_window, cfg.beta)
    return plain_amp()


def weighting_for(cfg: TrainConfig) -> Weighting:
    """The config's weighting rule, told whether its task has a reward; its
    `channel_weights` fix PPO's value heads (for training and for loading checkpoints)."""
    return make_weighting(cfg.weighting, task_has_reward(cfg.env.task))


def run_env_config(cfg: TrainConfig) -> EnvConfig:
    """The env a run implies (for training, evaluation, export and the viewers): its
    discriminators' window as the state history, and the tracked reference for tracking and
    ADD runs."""
    inputs = style_inputs(cfg) if cfg.reward == "amp" else []
    history = max([s.window for s in inputs] + [2])
    return replace(cfg.env, history=history, tracking=cfg.reward in ("tracking", "add"))


def build_prior(cfg: TrainConfig, device: torch.device) -> AdversarialPrior | None:
    """The run's discriminators: AMP's style terms, ADD's one differential term, or none
    (the tracking baseline)."""
    if cfg.reward == "add":
        return AdversarialPrior([StyleTerm.build("add", feature_dim(differential_features),
                                                 1.0, cfg.disc, device, differential=True)])
    return AdversarialPrior([StyleTerm.build(s.name, s.dim(), s.weight, cfg.disc, device)
                             for s in style_inputs(cfg)]) if cfg.reward == "amp" else None


def kl_scale(cfg: TrainConfig, samples: int) -> float:
    """The factor on PPO's KL target after `samples`: 1, then over the budget's last
    `anneal_span` linearly down to `anneal_to` (a wall-clock budget has no end in samples)."""
    if not cfg.anneal_span or cfg.sample_budget is None:
        return 1.0
    start = cfg.max_samples * (1.0 - cfg.anneal_span)
    done = min(max((samples - start) / (cfg.max_samples - start), 0.0), 1.0)
    return 1.0 - done * (1.0 - cfg.anneal_to)


STAGES = {"physics": "physics (simulator step)",
          "env": "observations, features, resets",
          "inference": "policy inference",
          "windows": "discriminator windows",
          "rewards": "style scoring, reward mix, returns",
          "ppo": "PPO update",
          "disc": "discriminator update"}
"""An iteration's stages, as `Trainer.timing` sums them, with what each holds: the
simulator's C step; the rest of `env.step` (PD targets, observations, features, resets,
style terminations); policy inference (actions, values); discriminator windows (each state's
features, built into inputs once per rollout); style scoring, reward mixing and returns; the
PPO update; the discriminator update."""

RANK_SEED_STRIDE = 10_000
"""Rank r's worlds, action noise and data batches are seeded from seed + r * this (rank 0
keeps the single-process seeds); the networks start from `seed` on every rank."""


class Trainer:
    """Under torch.distributed (torchrun) every rank builds one: its own `num_envs` worlds
    and seeds, identical learners (averaged gradients, pooled statistics)."""

    def __init__(self, cfg: TrainConfig, library: MotionLibrary):
        self.cfg = cfg
        self.device = torch.device(cfg.device)
        if cfg.torch_threads:
            torch.set_num_threads(cfg.torch_threads)
        torch.manual_seed(cfg.seed)  # network initialisation
        self.world = distributed.world_size()
        seed = cfg.seed + RANK_SEED_STRIDE * distributed.rank()
        self.inputs = style_inputs(cfg) if cfg.reward == "amp" else []
        env_cfg = run_env_config(cfg)
        if self.world > 1 and env_cfg.nthread == 0:  # this machine's cores split between ranks
            env_cfg = replace(env_cfg, nthread=max(1, usable_cores()
                                                   // distributed.local_world_size()))
        self.env = ImitationEnv(env_cfg, library, seed=seed, device=self.device)
        self.generator = torch.Generator().manual_seed(seed + 1)
        self.weighting = weighting_for(cfg)
        self.ppo = PPO(cfg.ppo, self.env.num_obs, self.env.num_actions, env_cfg.num_envs,
                       cfg.num_steps, self.device, torch.Generator().manual_seed(seed + 2),
                       self.weighting.channel_weights)
        self.prior = build_prior(cfg, self.device)
        distributed.broadcast_module(self.ppo.policy)
        # the evaluated and exported policy: an average of the weights over recent updates
        self.ema = (AveragedModel(self.ppo.policy, use_buffers=True,
                                  multi_avg_fn=get_ema_multi_avg_fn(cfg.policy_ema))
                    if cfg.policy_ema else None)
        for term in self.prior.terms if self.prior is not None else []:
            distributed.broadcast_module(term.disc)
        n, t = env_cfg.num_envs, cfg.num_steps
        # rollout buffers on the learner's device, where the env's tensors arrive
        dev = self.device
        # the rollout's new states, and (in iterate) the histories its episodes began from:
        # windows are built from their features, each state featurised once
        self._states = torch.zeros(t, n, self.env.history.shape[-1], device=dev)
        self._base_row = torch.zeros(t, n, dtype=torch.long)
        self._start = torch.zeros(t, n, dtype=torch.long)
        self._inputs: list[torch.Tensor] = []  # the last rollout's policy inputs (T, N, dim)
        self._valid = torch.zeros(t, n, dtype=torch.bool, device=dev)
        self._task_r = torch.zeros(t, n, device=dev)
        self._track_r = torch.zeros(t, n, device=dev)
        # ADD: the rollout's differences from the reference, its discriminator's inputs
        self._delta = (torch.zeros(t, n, self.prior.terms[0].disc.in_dim, device=dev)
                       if cfg.reward == "add" else None)
        self.iteration = 0
        self.samples = 0
        self.obs = self.env.reset()
        self.timing = dict.fromkeys(STAGES, 0.0)  # seconds per stage, summed over iterations
        self._episode_len: list[float] = []
        self._ep_steps = torch.zeros(n, device=dev)
        self.style_cut = bool(cfg.style_termination) and bool(self.inputs)
        self._low_style = torch.zeros(n, dtype=torch.long, device=dev)  # steps in a row
        self._style_cuts = 0

    # ----- one iteration ---------------------------------------------------------------
    def iterate(self) -> dict[str, float]:
        cfg, env, ppo = self.cfg, self.env, self.ppo
        tic = time.perf_counter
        spent = dict.fromkeys(STAGES, 0.0)
        physics0 = env.physics_s
        finished: list[torch.Tensor] = []
        bases = [env.history.clone()]  # where this rollout's episodes begin: rows 0..N-1
        row, begin = torch.arange(env.num_envs), torch.zeros(env.num_envs, dtype=torch.long)
        for step in range(cfg.num_steps):
            t0 = tic()
            actions = ppo.act(self.obs)
            t1 = tic()
            obs, task_r, term, trunc, info = env.step(actions)
            if self.style_cut:
                obs, term = self._style_termination(obs, term, trunc, info["window"])
            t2 = tic()
            ppo.process_env_step(None, term, trunc, info["final_obs"])  # rewards: _rewards
            t3 = tic()
            done = term | trunc
            self._states[step] = info["window"][:, -1]  # the new state, before any reset
            self._base_row[step], self._start[step] = row, begin
            if done.any():  # the reset worlds' episodes begin from their refilled history
                ids = torch.nonzero(done.cpu()).flatten()
                row = row.clone()
                row[ids] = sum(len(b) for b in bases) + torch.arange(len(ids))
                begin = begin.clone()
                begin[ids] = step + 1
                bases.append(env.history[done].clone())
            t4 = tic()
            self._valid[step] = info["valid"]
            self._task_r[step] = task_r
            if "tracking_reward" in info:
                self._track_r[step] = info["tracking_reward"]
            if self._delta is not None:
                self._delta[step] = info["tracking_delta"]
            self._ep_steps += 1
            if done.any():
                finished.append(self._ep_steps[done].clone())
                self._ep_steps[done] = 0
            self.obs = obs
            spent["env"] += t2 - t1
            spent["windows"] += t4 - t3
            spent["inference"] += (t1 - t0) + (t3 - t2) + (tic() - t4)
        spent["physics"] = env.physics_s - physics0  # inside env.step: moved out of "env"
        spent["env"] -= spent["physics"]
        # the policy's discriminator inputs: scored here, stored in the replay buffers (valid
        # windows only) after the PPO update
        t0 = tic()
        base = torch.cat(bases)
        self._inputs = ([self._delta] if self._delta is not None else
                        [rollout_inputs(s, base, self._base_row, self._start, self._states)
                         for s in self.inputs])
        policy_inputs = [x.flatten(0, 1) for x in self._inputs]
        t1 = tic()
        metrics = self._rewards(policy_inputs)
        ppo.compute_returns(self.obs)
        t2 = tic()
        ppo.kl_scale = kl_scale(cfg, self.samples)
        metrics.update({f"ppo/{k}": v for k, v in ppo.update().items()})
        metrics["ppo/kl_scale"] = ppo.kl_scale
        if self.ema is not None:
            self.ema.update_parameters(ppo.policy)
        t3 = tic()
        if self.prior is not None:
            if cfg.anneal_disc:
                for term in self.prior.terms:
                    for group in term.optimizer.param_groups:
                        group["lr"] = cfg.disc.lr * ppo.kl_scale
            valid = self._valid.flatten()
            self.prior.observe_policy([x[valid] for x in policy_inputs])
            metrics.update({f"disc/{k}": v for k, v in self.prior.update(
                self._data_inputs, cfg.disc.steps_per_iter, self.generator).items()})
            if self._delta is not None:  # the weights ADD's D puts on each feature group
                metrics.update({f"add/weight/{g}": v for g, v in group_sensitivity(
                    self.prior.terms[0], policy_inputs[0][valid],
                    differential_groups()).items()})
        t4 = tic()
        spent["windows"] += t1 - t0
        spent["rewards"] += t2 - t1
        spent["ppo"] += t3 - t2
        spent["disc"] += t4 - t3
        self.iteration += 1
        self.samples += cfg.num_steps * env.num_envs * self.world  # all ranks' samples
        for k, v in spent.items():
            self.timing[k] += v
        if finished:
            self._episode_len = torch.cat(finished).tolist()[-200:]
        n = cfg.num_steps * env.num_envs
        total = sum(spent.values())
        metrics.update({
            "iteration": self.iteration, "samples": self.samples,
            "episode_length": float(np.mean(self._episode_len)) if self._episode_len else 0.0,
            "sps/total": n / total, "sps/physics": n / max(spent["physics"], 1e-9),
            **{f"time/{k}_frac": v / total for k, v in spent.items()},
            "bad_states": env.bad_state_count,
            **({"episodes/style_terminations": self._style_cuts} if self.style_cut else {}),
        })
        return metrics

    def _style_termination(self, obs: torch.Tensor, term: torch.Tensor, trunc: torch.Tensor,
                           window: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """End the episodes whose style reward has stayed below `style_termination` for
        `style_termination_steps` steps: terminated, reset, their next observations
        replaced. Scored by the same discriminators the rollout's rewards will be."""
        cfg = self.cfg
        r, _ = self.prior.reward([s(window) for s in self.inputs])
        done = term | trunc
        low = (r < cfg.style_termination) & ~done
        self._low_style = torch.where(low, self._low_style + 1, 0)
        cut = self._low_style >= cfg.style_termination_steps
        if not bool(cut.any()):
            return obs, term
        ids = torch.nonzero(cut.cpu()).flatten().numpy()
        self._low_style[cut] = 0
        self._style_cuts += len(ids)
        return self.env.end_episodes(ids, obs), term | cut

    def _data_inputs(self, n: int) -> list[torch.Tensor]:
        if self._delta is not None:  # ADD: no difference from the reference
            return [zero_data(n, self._delta.shape[-1], self.device)]
        h = self.env.history.shape[1]
        w = data_windows(self.env.library, n, h, self.env.dt, self.generator, self.device)
        return [s(w) for s in self.inputs]

    def _rewards(self, policy_inputs: list[torch.Tensor]) -> dict[str, float]:
        """Write the iteration's mixed rewards into PPO storage (once); returns their means.
        Invalid steps (a world whose simulation blew up, `info["valid"]` False) get zero
        style reward."""
        storage = self.ppo.storage
        task = self._task_r if self.env.task.has_reward else None
        out: dict[str, float] = {}
        if self.prior is None:  # tracking baseline: imitation reward in the style slot
            style = self._track_r
            out["reward/tracking"] = float(style.mean())
        else:
            style, per = self.prior.reward(policy_inputs)
            style = style.reshape(self._task_r.shape)
            for k, v in per.items():
                out[f"reward/style_{k}"] = float(v.mean())
        style = torch.where(self._valid, style, torch.zeros_like(style))
        storage.set_rewards(self.weighting.combine(task, style).to(storage.rewards))
        # the means over all ranks, so that every rank's weighting moves alike
        means = distributed.all_mean(torch.stack([self._task_r.mean(), style.mean()]))
        self.weighting.update(float(means[0]) if task is not None else None, float(means[1]))
        out["reward/style"] = float(style.mean())
        out["reward/task"] = float(self._task_r.mean())
        out["reward/total"] = float(storage.rewards.mean())
        out.update({f"weighting/{k}": v for k, v in self.weighting.metrics().items()})
        return out

    @property
    def deployed_policy(self) -> torch.nn.Module:
        """The policy evaluations score and exports hold: the weights' moving average when
        the config keeps one, else the trained weights."""
        return self.ema.module if self.ema is not None else self.ppo.policy

    # ----- state -------------------------------------------------------------------------
    def state_dict(self) -> dict:
        ema = ({"ema": {"policy": self.ema.module.state_dict(),
                        "n_averaged": self.ema.n_averaged.clone()}}
               if self.ema is not None else {})
        return {**ema,
            "iteration": self.iteration, "samples": self.samples,
            "ppo": self.ppo.state_dict(),
            "prior": self.prior.state_dict() if self.prior is not None else {},
            "weighting": self.weighting.state_dict(),
            "env": self.env.state_dict(),
            "generator": self.generator.get_state(),
            "obs": self.obs, "ep_steps": self._ep_steps, "low_style": self._low_style,
            "style_cuts": self._style_cuts,
            "torch_rng": torch.get_rng_state(),
        }

    def load_state_dict(self, state: dict) -> None:
        self.iteration, self.samples = int(state["iteration"]), int(state["samples"])
        self.ppo.load_state_dict(state["ppo"])
        if self.prior is not None:
            self.prior.load_state_dict(state["prior"])
        self.weighting.load_state_dict(state["weighting"])
        if self.ema is not None:
            self.ema.module.load_state_dict(state["ema"]["policy"])
            self.ema.n_averaged.copy_(state["ema"]["n_averaged"])
        self.env.load_state_dict(state["env"])
        self.generator.set_state(state["generator"])
        self.obs = state["obs"]
        self._ep_steps = state["ep_steps"]
        if "low_style" in state:  # checkpoints before style termination: no counters
            self._low_style = state["low_style"].clone()
            self._style_cuts = int(state["style_cuts"])
        torch.set_rng_state(state["torch_rng"])
