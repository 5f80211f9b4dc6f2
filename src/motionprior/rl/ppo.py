"""Proximal Policy Optimisation with a clipped surrogate, for (AMP-style) vectorised envs.

Call order per iteration::

    for t in range(num_steps):
        actions = ppo.act(obs)
        obs, rewards, terminated, truncated, final_obs = env.step(actions)
        ppo.process_env_step(rewards, terminated, truncated, final_obs)
    # rewards known only after the rollout: pass None above, then ppo.storage.set_rewards(r)
    ppo.compute_returns(obs)
    stats = ppo.update()

Observation normalisation: the normaliser's statistics are updated once per iteration, at the
end of ``update``, from the observations of that rollout. So a rollout and the update that
consumes it see the same normaliser: stored log-probs and values stay exactly those of the
behaviour policy and the first epoch starts at ratio 1. The first rollout therefore runs with the
identity normaliser (mean 0, var 1, clipped at ``obs_clip``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import torch
from torch import nn

from motionprior.nn import distributed
from motionprior.rl.networks import Activation, ActorCritic
from motionprior.rl.storage import RolloutStorage


@dataclass
class PPOConfig:
    gamma: float = 0.99
    """Discount factor."""
    lam: float = 0.95
    """GAE lambda: 0 is one-step TD, 1 is the Monte-Carlo return."""
    clip: float = 0.2
    """Probability-ratio clip range epsilon of the surrogate objective."""
    value_clip: float | None = 0.2
    """Clip new values to old_value +- this in the value loss (None: plain squared error)."""
    value_loss_coef: float = 1.0
    """Weight of the value loss."""
    entropy_coef: float = 0.0
    """Weight of the entropy bonus (has no effect when the std is fixed)."""
    bound_loss_coef: float = 10.0
    """Weight of the penalty on action means beyond +-action_bound (as in the AMP code)."""
    action_bound: float = 1.0
    """Soft bound on action means; actions in [-1, 1] are mapped to PD targets by the env."""
    learning_rate: float = 3e-4
    """Adam learning rate (the start value when the schedule is adaptive)."""
    schedule: Literal["fixed", "adaptive"] = "adaptive"
    """'adaptive' scales the learning rate by 1.5 per minibatch to keep the KL near desired_kl."""
    desired_kl: float = 0.05
    """Target KL(old || new) per minibatch for the adaptive schedule. At 0.05 about half the
    samples hit the ratio clip (clip fraction 0.4-0.55 in the walk runs); 0.01 learned more
    slowly in one trial (results/samples-to-0.05)."""
    max_grad_norm: float = 1.0
    """Gradient-norm clip, applied to actor and critic separately so that a large early value
    loss does not shrink the policy step through a shared norm."""
    num_epochs: int = 4
    """Passes over the rollout per update."""
    num_minibatches: int = 4
    """Minibatches per epoch; the batch is num_steps * num_envs samples."""
    normalize_advantages: bool = True
    """Standardise advantages over the whole rollout before the update."""
    actor_hidden: tuple[int, ...] = (256, 128)
    """Hidden layer sizes of the policy MLP."""
    critic_hidden: tuple[int, ...] = (256, 128)
    """Hidden layer sizes of the value MLP."""
    activation: Activation = "elu"
    """Hidden activation of both MLPs."""
    init_std: float = 0.1
    """Initial action std, in normalised action units: 0.1 (with reference-state resets
    only) halved the samples to a stable walk against 0.2 (results/efficiency). AMP's fixed
    0.055 (exp(-2.9)) pinned the adaptive learning rate at its floor here (any step exceeded
    the KL target)."""
    learn_std: bool = True
    """Train the log-std (it falls as the policy settles); False keeps it at init_std."""
    obs_clip: float = 5.0
    """Normalised observations are clipped to +- this."""


def clipped_surrogate(
    log_prob: torch.Tensor, old_log_prob: torch.Tensor, advantages: torch.Tensor, clip: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """PPO policy loss ``-mean(min(r A, clip(r, 1-eps, 1+eps) A))`` and the clip fraction
    (share of samples with ``|r - 1| > eps``)."""
    ratio = torch.exp(log_prob - old_log_prob)
    surrogate = -advantages * ratio
    surrogate_clipped = -advantages * ratio.clamp(1.0 - clip, 1.0 + clip)
    loss = torch.max(surrogate, surrogate_clipped).mean()
    clip_fraction = ((ratio - 1.0).abs() > clip).float().mean()
    return loss, clip_fraction.detach()


def value_loss(
    values: torch.Tensor, old_values: torch.Tensor, returns: torch.Tensor, clip: float | None
) -> torch.Tensor:
    """Per value head (last dim), the squared error to the returns; with ``clip`` the
    pessimistic max of the unclipped and the clipped (old_value +- clip) error, which keeps the
    critic near its rollout values. (B, C) inputs -> (C,) losses."""
    error = (values - returns).square()
    if clip is not None:
        clipped = old_values + (values - old_values).clamp(-clip, clip)
        error = torch.max(error, (clipped - returns).square())
    return error.mean(0)


def bound_loss(mean: torch.Tensor, bound: float) -> torch.Tensor:
    """Quadratic penalty on action means outside ``[-bound, bound]``, summed over dims."""
    over = torch.relu(mean - bound).square() + torch.relu(-mean - bound).square()
    return over.sum(-1).mean()


def gaussian_kl(
    mu_old: torch.Tensor, std_old: torch.Tensor, mu: torch.Tensor, std: torch.Tensor
) -> torch.Tensor:
    """KL(old || new) of diagonal Gaussians, summed over action dims, per sample."""
    kl = (
        torch.log(std / std_old)
        + (std_old.square() + (mu_old - mu).square()) / (2.0 * std.square())
        - 0.5
    )
    return kl.sum(-1)


def build_policy(cfg: PPOConfig, num_obs: int, num_actions: int, num_values: int = 1
                 ) -> ActorCritic:
    """The actor-critic a PPO learner with `cfg` trains (also how checkpoints rebuild it)."""
    return ActorCritic(num_obs, num_actions, actor_hidden=cfg.actor_hidden,
                       critic_hidden=cfg.critic_hidden, activation=cfg.activation,
                       init_std=cfg.init_std, learn_std=cfg.learn_std, obs_clip=cfg.obs_clip,
                       num_values=num_values)


def standardized_mix(advantages: torch.Tensor, weights: torch.Tensor, standardize: bool
                     ) -> torch.Tensor:
    """(B, C) per-channel advantages -> (B,): each channel standardised over the batch (if
    `standardize`), then weighted and summed. One channel of weight 1 is plain PPO."""
    if standardize:  # over every rank's batch together
        mean, std = distributed.mean_std(advantages)
        advantages = (advantages - mean) / (std + 1e-8)
    return (advantages * weights).sum(-1)


def explained_variance(values: torch.Tensor, returns: torch.Tensor) -> torch.Tensor:
    """Per channel 1 - Var(R - V) / Var(R): 1 for a perfect critic, 0 for a constant one."""
    return 1.0 - (returns - values).var(0) / returns.var(0).clamp_min(1e-8)


class PPO:
    """PPO learner owning the actor-critic, its Adam optimiser and the rollout storage.

    ``channel_weights``: one weight per reward channel. Each channel has its own value head
    and GAE; the update standardises each channel's advantages and mixes them with these
    weights (one channel: plain PPO).
    ``generator`` (a ``torch.Generator`` on ``device``) drives the action noise and the
    minibatch order; None uses torch's global RNG.
    """

    def __init__(
        self,
        cfg: PPOConfig,
        num_obs: int,
        num_actions: int,
        num_envs: int,
        num_steps: int,
        device: torch.device | str = "cpu",
        generator: torch.Generator | None = None,
        channel_weights: tuple[float, ...] = (1.0,),
    ):
        if not channel_weights:
            raise ValueError("need at least one reward channel")
        self.cfg = cfg
        self.device = torch.device(device)
        self.generator = generator
        c = len(channel_weights)
        self.channel_weights = torch.tensor(channel_weights, dtype=torch.float32,
                                            device=self.device)
        self.policy = build_policy(cfg, num_obs, num_actions, c).to(self.device)
        self.learning_rate = cfg.learning_rate
        self.kl_scale = 1.0  # the adaptive schedule aims at desired_kl x this (annealing)
        self.optimizer = torch.optim.Adam(self.policy.parameters(), lr=cfg.learning_rate)
        self._actor_params = self.policy.actor_parameters()
        self._critic_params = list(self.policy.critic.parameters())
        self.storage = RolloutStorage(num_steps, num_envs, num_obs, num_actions, self.device, c)
        self._pending: tuple[torch.Tensor, ...] | None = None

    def _tensor(self, x: Any, dtype: torch.dtype = torch.float32) -> torch.Tensor:
        return torch.as_tensor(x, dtype=dtype, device=self.device)

    @torch.no_grad()
    def act(self, obs: torch.Tensor) -> torch.Tensor:
        """Sample actions for ``obs`` (N, num_obs) and remember the transition's policy half."""
        if self._pending is not None:
            raise RuntimeError("act() called twice without process_env_step()")
        # Cloned so an env that reuses its obs buffer, or a runner that clamps actions in place,
        # cannot change what is stored.
        obs = self._tensor(obs).clone()
        actions, log_probs, values, mus = self.policy.act(obs, self.generator)
        self._pending = (obs, actions, log_probs, values, mus)
        return actions.clone()

    @torch.no_grad()
    def process_env_step(
        self,
        rewards: torch.Tensor | None,
        terminated: torch.Tensor,
        truncated: torch.Tensor,
        final_obs: torch.Tensor | None,
    ) -> None:
        """Store the transition started by ``act``. ``rewards`` (N,) or (N, channels); None:
        the rollout's rewards come later, all at once, through ``storage.set_rewards``.

        ``final_obs`` (N, num_obs) is the observation reached before an auto-reset; it is only
        used where ``truncated & ~terminated`` (time-outs), adding ``gamma * V(final_obs)`` as
        the bootstrap term. Rows of other envs may hold anything. Pass None only if no env can
        be truncated this step.
        """
        if self._pending is None:
            raise RuntimeError("process_env_step() called without act()")
        obs, actions, log_probs, values, mus = self._pending
        rewards = None if rewards is None else self._tensor(rewards)
        terminated = self._tensor(terminated, torch.bool).reshape(-1)
        truncated = self._tensor(truncated, torch.bool).reshape(-1)
        bootstrap = torch.zeros(len(terminated), len(self.channel_weights), device=self.device)
        time_out = truncated & ~terminated
        if final_obs is not None and bool(time_out.any()):
            # the critic sees the time-outs' rows only: other rows of final_obs may hold
            # anything (a non-finite value must not reach the storage), and are not needed
            ids = torch.nonzero(time_out).flatten()
            bootstrap[ids] = self.cfg.gamma * self.policy.value(self._tensor(final_obs)[ids])
        dones = (terminated | truncated).float()
        self.storage.add(obs, actions, log_probs, values, mus, rewards, bootstrap, dones)
        self._pending = None

    @torch.no_grad()
    def compute_returns(self, last_obs: torch.Tensor) -> None:
        """GAE over the full storage; ``last_obs`` is the observation after the last step."""
        last_values = self.policy.value(self._tensor(last_obs))
        self.storage.compute_returns(last_values, self.cfg.gamma, self.cfg.lam)

    def _adapt_learning_rate(self, kl: float) -> None:
        target = self.cfg.desired_kl * self.kl_scale
        if kl > 2.0 * target:
            self.learning_rate = max(1e-5, self.learning_rate / 1.5)
        elif 0.0 < kl < 0.5 * target:
            self.learning_rate = min(1e-2, self.learning_rate * 1.5)
        for group in self.optimizer.param_groups:
            group["lr"] = self.learning_rate

    def update(self) -> dict[str, float]:
        """Run the PPO epochs on the stored rollout, then update the obs normaliser and clear
        the storage. Returns minibatch-averaged losses and diagnostics."""
        cfg = self.cfg
        s = self.storage
        if not s.full:
            raise RuntimeError(f"rollout has {s.step}/{s.num_steps} steps")
        obs = s.obs.flatten(0, 1)
        actions = s.actions.flatten(0, 1)
        old_log_probs = s.log_probs.flatten()
        old_values = s.values.flatten(0, 1)
        old_mus = s.mus.flatten(0, 1)
        returns = s.returns.flatten(0, 1)
        advantages = standardized_mix(s.advantages.flatten(0, 1), self.channel_weights,
                                      cfg.normalize_advantages)
        old_std = self.policy.std.detach().clone()

        # Accumulated on-device and read once at the end (the adaptive schedule's kl.item()
        # still reads one number per minibatch).
        c = s.num_channels
        totals = torch.zeros(6 + c, device=self.device)
        num_updates = 0
        for idx in s.minibatches(cfg.num_minibatches, cfg.num_epochs, self.generator):
            log_prob, entropy, value, mu = self.policy.evaluate_with_mean(obs[idx], actions[idx])
            surrogate, clip_fraction = clipped_surrogate(
                log_prob, old_log_probs[idx], advantages[idx], cfg.clip
            )
            v_losses = value_loss(value, old_values[idx], returns[idx], cfg.value_clip)
            v_loss = v_losses.mean()
            b_loss = bound_loss(mu, cfg.action_bound)
            entropy = entropy.mean()
            loss = (
                surrogate
                + cfg.value_loss_coef * v_loss
                - cfg.entropy_coef * entropy
                + cfg.bound_loss_coef * b_loss
            )
            with torch.no_grad():  # all ranks adapt the learning rate alike
                kl = distributed.all_mean(
                    gaussian_kl(old_mus[idx], old_std, mu, self.policy.std).mean())
            if cfg.schedule == "adaptive":
                self._adapt_learning_rate(kl.item())

            self.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            distributed.average_gradients(self.policy.parameters())
            nn.utils.clip_grad_norm_(self._actor_params, cfg.max_grad_norm)
            nn.utils.clip_grad_norm_(self._critic_params, cfg.max_grad_norm)
            self.optimizer.step()

            totals += torch.stack(
                (
                    surrogate.detach(),
                    v_loss.detach(),
                    entropy.detach(),
                    b_loss.detach(),
                    kl,
                    clip_fraction,
                    *v_losses.detach(),
                )
            )
            num_updates += 1

        ev = explained_variance(old_values, returns).tolist()
        self.policy.obs_norm.update(s.obs)
        s.clear()
        names = (
            "surrogate_loss",
            "value_loss",
            "entropy",
            "bound_loss",
            "approx_kl",
            "clip_fraction",
        )
        means = (totals / num_updates).tolist()
        stats = dict(zip(names, means[:6], strict=True))
        for i in range(c):  # per value head: its loss and how much of its returns it explains
            suffix = f"/{i}" if c > 1 else ""
            if c > 1:
                stats[f"value_loss{suffix}"] = means[6 + i]
            stats[f"explained_var{suffix}"] = ev[i]
        stats["lr"] = self.learning_rate
        stats["std"] = self.policy.std.mean().item()
        return stats

    @torch.no_grad()
    def act_inference(self, obs: torch.Tensor) -> torch.Tensor:
        """Deterministic (mean) action; touches neither storage nor normaliser statistics."""
        return self.policy.act_inference(self._tensor(obs))

    def state_dict(self) -> dict[str, Any]:
        """Networks, normaliser, log-std, optimiser, current lr and (if any) generator state."""
        state: dict[str, Any] = {
            "policy": self.policy.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "learning_rate": self.learning_rate,
        }
        if self.generator is not None:
            state["generator"] = self.generator.get_state()
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.policy.load_state_dict(state["policy"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.learning_rate = state["learning_rate"]
        for group in self.optimizer.param_groups:
            group["lr"] = self.learning_rate
        if self.generator is not None and "generator" in state:
            self.generator.set_state(state["generator"])
        self.storage.clear()
        self._pending = None
