"""Actor-critic networks for PPO."""

from __future__ import annotations

import math

import torch
from torch import nn
from torch.distributions import Normal

from motionprior.nn.mlp import Activation, mlp
from motionprior.nn.normalizer import RunningNorm


def _orthogonal_init(net: nn.Sequential, last_gain: float) -> None:
    linears = [m for m in net if isinstance(m, nn.Linear)]
    for i, layer in enumerate(linears):
        gain = last_gain if i == len(linears) - 1 else math.sqrt(2.0)
        nn.init.orthogonal_(layer.weight, gain=gain)
        nn.init.zeros_(layer.bias)


class ActorCritic(nn.Module):
    """Separate actor and critic MLPs sharing one observation normaliser. The critic has one
    output (value head) per reward channel: values are ``(batch, num_values)``.

    The policy is a diagonal Gaussian whose log-std does not depend on the observation. With
    ``learn_std=False`` the log-std is a buffer: it is saved and moved with the module but the
    optimiser never sees it, so the exploration noise stays at ``init_std``.
    """

    log_std: torch.Tensor

    def __init__(
        self,
        num_obs: int,
        num_actions: int,
        actor_hidden: tuple[int, ...] = (256, 128),
        critic_hidden: tuple[int, ...] = (256, 128),
        activation: Activation = "elu",
        init_std: float = 0.2,
        learn_std: bool = True,
        obs_clip: float = 5.0,
        num_values: int = 1,
    ):
        super().__init__()
        self.num_obs = num_obs
        self.num_actions = num_actions
        self.obs_norm = RunningNorm(num_obs, clip=obs_clip)
        self.actor = mlp(num_obs, actor_hidden, num_actions, activation)
        self.critic = mlp(num_obs, critic_hidden, num_values, activation)
        # A small last actor layer makes the initial mean ~0 for every observation, so early
        # behaviour is set by init_std rather than by random weights.
        _orthogonal_init(self.actor, last_gain=0.01)
        _orthogonal_init(self.critic, last_gain=1.0)
        log_std = torch.full((num_actions,), math.log(init_std))
        if learn_std:
            self.log_std = nn.Parameter(log_std)
        else:
            self.register_buffer("log_std", log_std)

    @property
    def std(self) -> torch.Tensor:
        return self.log_std.exp()

    def actor_parameters(self) -> list[nn.Parameter]:
        """Parameters the policy loss trains (actor MLP and, if learned, the log-std)."""
        params = list(self.actor.parameters())
        if isinstance(self.log_std, nn.Parameter):
            params.append(self.log_std)
        return params

    def distribution(self, obs: torch.Tensor) -> Normal:
        mean = self.actor(self.obs_norm(obs))
        return Normal(mean, self.std.expand_as(mean), validate_args=False)

    def value(self, obs: torch.Tensor) -> torch.Tensor:
        """Critic estimates, shape ``(batch, num_values)``."""
        return self.critic(self.obs_norm(obs))

    def act(
        self, obs: torch.Tensor, generator: torch.Generator | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """Sample actions. Returns ``(action, log_prob, value, mean)``; log_prob sums over dims.

        Sampling is written out (instead of ``Normal.sample``) so it can use ``generator``.
        """
        obs_n = self.obs_norm(obs)
        mean = self.actor(obs_n)
        value = self.critic(obs_n)
        log_std = self.log_std
        noise = torch.randn(mean.shape, generator=generator, device=mean.device, dtype=mean.dtype)
        action = mean + noise * log_std.exp()
        log_prob = (-0.5 * noise.square() - log_std).sum(-1) - 0.5 * math.log(2 * math.pi) * (
            self.num_actions
        )
        return action, log_prob, value, mean

    def act_inference(self, obs: torch.Tensor) -> torch.Tensor:
        """Deterministic action (the Gaussian mean)."""
        return self.actor(self.obs_norm(obs))

    def evaluate(
        self, obs: torch.Tensor, actions: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Return ``(log_prob, entropy, value)`` of ``actions`` under the current networks."""
        log_prob, entropy, value, _ = self.evaluate_with_mean(obs, actions)
        return log_prob, entropy, value

    def evaluate_with_mean(
        self, obs: torch.Tensor, actions: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """Like ``evaluate`` but also returns the action mean (PPO needs it for KL and bounds)."""
        obs_n = self.obs_norm(obs)
        mean = self.actor(obs_n)
        dist = Normal(mean, self.std.expand_as(mean), validate_args=False)
        value = self.critic(obs_n)
        return dist.log_prob(actions).sum(-1), dist.entropy().sum(-1), value, mean
