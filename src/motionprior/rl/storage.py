"""Fixed-size on-policy rollout buffer with GAE(lambda)."""

from __future__ import annotations

from collections.abc import Iterator

import torch


class RolloutStorage:
    """Preallocated ``(num_steps, num_envs, ...)`` tensors for one rollout.

    Reward channels: ``rewards``, ``values``, ``bootstrap``, ``returns`` and ``advantages`` are
    ``(num_steps, num_envs, num_channels)``, one GAE per channel (a critic head per channel);
    one channel is the usual single reward. Inputs of shape ``(num_envs,)`` fill one channel.

    ``rewards`` is written per step by ``add``, or, when ``add`` got None (a reward that is only
    known after the rollout, e.g. a style reward computed in one batch), once for the whole
    rollout by ``set_rewards`` before ``compute_returns``. The time-out bootstrap
    ``gamma * V(final_obs)`` is kept in its own tensor ``bootstrap``.
    ``dones`` marks that an episode ended at step t (terminated or truncated): the
    return recursion stops there, and for truncations ``bootstrap`` supplies the missing tail.
    """

    def __init__(
        self,
        num_steps: int,
        num_envs: int,
        num_obs: int,
        num_actions: int,
        device: torch.device | str = "cpu",
        num_channels: int = 1,
    ):
        if num_channels < 1:
            raise ValueError(f"num_channels must be >= 1, got {num_channels}")
        self.num_steps = num_steps
        self.num_envs = num_envs
        self.num_channels = num_channels
        self.device = torch.device(device)

        def zeros(*shape: int) -> torch.Tensor:
            return torch.zeros(num_steps, num_envs, *shape, device=self.device)

        self.obs = zeros(num_obs)
        self.actions = zeros(num_actions)
        self.mus = zeros(num_actions)
        self.log_probs = zeros()
        c = num_channels
        self.values = zeros(c)
        self.rewards = zeros(c)
        self.bootstrap = zeros(c)
        self.dones = zeros()
        self.returns = zeros(c)
        self.advantages = zeros(c)
        self.step = 0
        self._missing_rewards = 0  # steps added without a reward, awaiting set_rewards

    @property
    def full(self) -> bool:
        return self.step == self.num_steps

    def add(
        self,
        obs: torch.Tensor,
        actions: torch.Tensor,
        log_probs: torch.Tensor,
        values: torch.Tensor,
        mus: torch.Tensor,
        rewards: torch.Tensor | None,
        bootstrap: torch.Tensor,
        dones: torch.Tensor,
    ) -> None:
        """Write one transition for all envs at the current step (rewards None: supplied later
        by `set_rewards`)."""
        if self.step >= self.num_steps:
            raise RuntimeError("RolloutStorage is full; call clear() after the update")
        t = self.step
        self.obs[t].copy_(obs)
        self.actions[t].copy_(actions)
        self.log_probs[t].copy_(log_probs)
        self.values[t].copy_(values.reshape(self.values[t].shape))
        self.mus[t].copy_(mus)
        if rewards is None:
            self._missing_rewards += 1
        else:
            self.rewards[t].copy_(rewards.reshape(self.rewards[t].shape))
        self.bootstrap[t].copy_(bootstrap.reshape(self.bootstrap[t].shape))
        self.dones[t].copy_(dones)
        self.step += 1

    def set_rewards(self, rewards: torch.Tensor) -> None:
        """The whole rollout's rewards, written once: (num_steps, num_envs) for one channel,
        (num_steps, num_envs, num_channels) for several."""
        if not self.full:
            raise RuntimeError(f"rollout has {self.step}/{self.num_steps} steps")
        if rewards.numel() != self.rewards.numel():
            raise ValueError(f"rewards of shape {tuple(rewards.shape)} for storage of "
                             f"{tuple(self.rewards.shape)}")
        self.rewards.copy_(rewards.reshape(self.rewards.shape))
        self._missing_rewards = 0

    def clear(self) -> None:
        self.step = 0
        self._missing_rewards = 0

    @torch.no_grad()
    def compute_returns(self, last_values: torch.Tensor, gamma: float, lam: float) -> None:
        """Fill ``advantages`` and ``returns`` with GAE(lambda), per reward channel.

        delta_t = r_t + b_t + gamma * V_{t+1} * (1 - done_t) - V_t
        A_t     = delta_t + gamma * lam * (1 - done_t) * A_{t+1}
        R_t     = A_t + V_t,   with V_T = ``last_values`` (the critic on the obs after the
        rollout) and A_T = 0.
        """
        if not self.full:
            raise RuntimeError(f"rollout has {self.step}/{self.num_steps} steps")
        if self._missing_rewards:
            raise RuntimeError(f"{self._missing_rewards} steps lack rewards: call set_rewards")
        not_done = (1.0 - self.dones)[..., None]
        last = last_values.reshape(1, self.num_envs, self.num_channels)
        next_values = torch.cat((self.values[1:], last), dim=0)
        # Everything except the recursion is vectorised over time as well as envs.
        deltas = self.rewards + self.bootstrap + gamma * next_values * not_done - self.values
        decay = gamma * lam * not_done
        adv = torch.zeros_like(last[0])
        for t in reversed(range(self.num_steps)):
            adv = deltas[t] + decay[t] * adv
            self.advantages[t] = adv
        self.returns.copy_(self.advantages + self.values)

    def minibatches(
        self, num_minibatches: int, num_epochs: int, generator: torch.Generator | None = None
    ) -> Iterator[torch.Tensor]:
        """Yield index tensors into the flattened ``(num_steps * num_envs)`` batch.

        Each epoch is a fresh permutation split into ``num_minibatches`` near-equal parts, so
        every sample is used once per epoch even when the sizes do not divide.
        ``generator`` (on the storage device) makes the order reproducible.
        """
        batch_size = self.num_steps * self.num_envs
        if not 1 <= num_minibatches <= batch_size:
            raise ValueError(f"num_minibatches={num_minibatches} for batch of {batch_size}")
        for _ in range(num_epochs):
            perm = torch.randperm(batch_size, generator=generator, device=self.device)
            yield from perm.tensor_split(num_minibatches)
