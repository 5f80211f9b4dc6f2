"""GAE(lambda) in RolloutStorage against hand-computed numbers."""

import pytest
import torch

from motionprior.rl.storage import RolloutStorage


def _fill(
    storage: RolloutStorage,
    rewards: list[list[float]],
    values: list[list[float]],
    bootstrap: list[list[float]],
    dones: list[list[float]],
) -> None:
    n, d = storage.num_envs, storage.device
    for t in range(storage.num_steps):
        storage.add(
            obs=torch.zeros(n, 1, device=d),
            actions=torch.zeros(n, 1, device=d),
            log_probs=torch.zeros(n, device=d),
            values=torch.tensor(values[t], device=d),
            mus=torch.zeros(n, 1, device=d),
            rewards=torch.tensor(rewards[t], device=d),
            bootstrap=torch.tensor(bootstrap[t], device=d),
            dones=torch.tensor(dones[t], device=d),
        )


def test_gae_hand_computed_termination_and_timeout(device: str) -> None:
    gamma, lam = 0.9, 0.5  # gamma * lam = 0.45
    storage = RolloutStorage(num_steps=3, num_envs=2, num_obs=1, num_actions=1, device=device)
    # Rows are time steps t = 0, 1, 2; columns are env 0, env 1.
    # env 0: terminated at t=1 (no bootstrap). env 1: timed out at t=0 with V(final_obs) = 4.0,
    # so the runner-side bootstrap is gamma * 4.0 = 3.6.
    _fill(
        storage,
        rewards=[[1.0, 1.0], [2.0, 0.0], [3.0, 1.0]],
        values=[[0.5, 1.0], [1.0, 2.0], [1.5, 3.0]],
        bootstrap=[[0.0, 3.6], [0.0, 0.0], [0.0, 0.0]],
        dones=[[0.0, 1.0], [1.0, 0.0], [0.0, 0.0]],
    )
    storage.compute_returns(torch.tensor([2.0, 1.0], device=device), gamma, lam)

    # env 0 (last value 2.0):
    #   t=2: delta = 3 + 0.9*2.0 - 1.5 = 3.3                      A2 = 3.3
    #   t=1: done  -> delta = 2 + 0 - 1.0 = 1.0                   A1 = 1.0 (recursion cut)
    #   t=0: delta = 1 + 0.9*1.0 - 0.5 = 1.4                      A0 = 1.4 + 0.45*1.0 = 1.85
    #   returns = A + V = [1.85+0.5, 1.0+1.0, 3.3+1.5] = [2.35, 2.0, 4.8]
    # env 1 (last value 1.0):
    #   t=2: delta = 1 + 0.9*1.0 - 3.0 = -1.1                     A2 = -1.1
    #   t=1: delta = 0 + 0.9*3.0 - 2.0 = 0.7                      A1 = 0.7 + 0.45*(-1.1) = 0.205
    #   t=0: done, bootstrap 3.6 -> delta = 1 + 3.6 - 1.0 = 3.6   A0 = 3.6 (recursion cut)
    #   returns = [3.6+1.0, 0.205+2.0, -1.1+3.0] = [4.6, 2.205, 1.9]
    expected_adv = torch.tensor([[1.85, 3.6], [1.0, 0.205], [3.3, -1.1]])
    expected_ret = torch.tensor([[2.35, 4.6], [2.0, 2.205], [4.8, 1.9]])
    torch.testing.assert_close(storage.advantages[..., 0].cpu(), expected_adv)
    torch.testing.assert_close(storage.returns[..., 0].cpu(), expected_ret)


def test_overwriting_rewards_keeps_bootstrap(device: str) -> None:
    storage = RolloutStorage(num_steps=1, num_envs=1, num_obs=1, num_actions=1, device=device)
    _fill(storage, rewards=[[5.0]], values=[[0.0]], bootstrap=[[2.0]], dones=[[1.0]])
    storage.rewards.fill_(1.0)  # e.g. the runner replacing task reward by a style reward
    storage.compute_returns(torch.tensor([100.0], device=device), gamma=0.9, lam=0.95)
    # done -> last value ignored; return = new reward 1 + bootstrap 2 = 3.
    assert storage.returns.item() == pytest.approx(3.0)


def test_gamma_lam_one_without_dones_is_reward_to_go_plus_last_value(device: str) -> None:
    steps, envs = 5, 3
    gen = torch.Generator().manual_seed(0)
    rewards = torch.randn(steps, envs, generator=gen)
    values = torch.randn(steps, envs, generator=gen)
    last = torch.randn(envs, generator=gen)
    storage = RolloutStorage(steps, envs, num_obs=1, num_actions=1, device=device)
    zeros = [[0.0] * envs] * steps
    _fill(storage, rewards.tolist(), values.tolist(), zeros, zeros)
    storage.compute_returns(last.to(device), gamma=1.0, lam=1.0)

    reward_to_go = rewards.flip(0).cumsum(0).flip(0)
    torch.testing.assert_close(storage.returns[..., 0].cpu(), reward_to_go + last)
    torch.testing.assert_close(storage.advantages[..., 0].cpu(), reward_to_go + last - values)


def test_storage_guards_and_minibatches_cover_batch(device: str) -> None:
    storage = RolloutStorage(num_steps=2, num_envs=5, num_obs=1, num_actions=1, device=device)
    with pytest.raises(RuntimeError):
        storage.compute_returns(torch.zeros(5, device=device), 0.99, 0.95)
    zeros = [[0.0] * 5] * 2
    _fill(storage, zeros, zeros, zeros, zeros)
    with pytest.raises(RuntimeError):
        _fill(storage, zeros, zeros, zeros, zeros)

    def batches(seed: int) -> list[torch.Tensor]:
        gen = torch.Generator(device=device).manual_seed(seed)
        return list(storage.minibatches(num_minibatches=3, num_epochs=2, generator=gen))

    first = batches(1)
    assert len(first) == 6
    for epoch in (first[:3], first[3:]):
        # 10 samples in 3 minibatches: every index exactly once per epoch.
        assert sorted(torch.cat(epoch).tolist()) == list(range(10))
        assert sorted(len(b) for b in epoch) == [3, 3, 4]
    assert all(torch.equal(a, b) for a, b in zip(first, batches(1), strict=True))
    assert not all(torch.equal(a, b) for a, b in zip(first, batches(2), strict=True))
