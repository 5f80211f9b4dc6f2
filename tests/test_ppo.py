"""PPO losses, normaliser, checkpointing and an end-to-end learning check."""

import io
import math

import numpy as np
import pytest
import torch

from motionprior.nn.normalizer import RunningNorm
from motionprior.rl.networks import ActorCritic
from motionprior.rl.ppo import (
    PPO,
    PPOConfig,
    bound_loss,
    clipped_surrogate,
    standardized_mix,
    value_loss,
)


class BanditVecEnv:
    """One-step contextual bandit: obs ~ N(0, I_4), reward = exp(-||a - W obs||^2).

    Every step terminates and a fresh context is drawn (the auto-reset), so the optimal policy
    is a = W obs. With W below, W W^T = 0.5625 I, so the zero-mean initial policy with std s
    scores E[r] = 1 / (1 + 2 (0.5625 + s^2)), the best policy with std s scores 1 / (1 + 2 s^2)
    and the deterministic optimum scores 1.
    """

    def __init__(self, num_envs: int, device: str, seed: int):
        self.device = device
        self.gen = torch.Generator(device=device).manual_seed(seed)
        self.w = torch.tensor([[0.5, -0.5, 0.25, 0.0], [0.0, 0.25, 0.5, -0.5]], device=device)
        self.num_envs = num_envs
        self.obs = self._sample()

    def _sample(self) -> torch.Tensor:
        return torch.randn(self.num_envs, 4, generator=self.gen, device=self.device)

    def reward(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        return torch.exp(-(actions - obs @ self.w.T).square().sum(-1))

    def step(self, actions: torch.Tensor):
        rewards = self.reward(self.obs, actions)
        final_obs = self.obs
        self.obs = self._sample()
        terminated = torch.ones(self.num_envs, dtype=torch.bool, device=self.device)
        truncated = torch.zeros_like(terminated)
        return self.obs, rewards, terminated, truncated, final_obs


def _small_cfg(**overrides) -> PPOConfig:
    cfg = PPOConfig(actor_hidden=(64, 64), critic_hidden=(64, 64), init_std=0.3)
    for key, value in overrides.items():
        setattr(cfg, key, value)
    return cfg


def _iterate(ppo: PPO, env: BanditVecEnv, num_steps: int) -> tuple[float, dict[str, float]]:
    obs = env.obs
    rewards_sum = torch.zeros((), device=env.device)
    for _ in range(num_steps):
        actions = ppo.act(obs)
        obs, rewards, terminated, truncated, final_obs = env.step(actions)
        ppo.process_env_step(rewards, terminated, truncated, final_obs)
        rewards_sum += rewards.mean()
    ppo.compute_returns(obs)
    total = rewards_sum.item() / num_steps
    return total, ppo.update()


def _make(cfg: PPOConfig, device: str, seed: int, envs: int = 64, steps: int = 8):
    torch.manual_seed(seed)
    gen = torch.Generator(device=device).manual_seed(seed)
    return PPO(
        cfg, num_obs=4, num_actions=2, num_envs=envs, num_steps=steps, device=device, generator=gen
    )


def test_clipped_surrogate_hand_values() -> None:
    # ratio r = exp(log_prob - old_log_prob); eps = 0.2; per-sample loss = -min(r A, clip(r) A).
    ratios = torch.tensor([1.5, 0.5, 1.5, 0.5, 1.1])
    adv = torch.tensor([1.0, 1.0, -1.0, -1.0, 2.0])
    log_prob = ratios.log().requires_grad_()
    loss, clip_fraction = clipped_surrogate(log_prob, torch.zeros(5), adv, clip=0.2)
    # r=1.5,A=+1: min(1.5, 1.2) = 1.2  -> -1.2 (clipped branch)
    # r=0.5,A=+1: min(0.5, 0.8) = 0.5  -> -0.5 (unclipped: worse than old, not clipped)
    # r=1.5,A=-1: min(-1.5,-1.2) = -1.5 -> 1.5 (unclipped)
    # r=0.5,A=-1: min(-0.5,-0.8) = -0.8 -> 0.8 (clipped branch)
    # r=1.1,A=+2: inside the range      -> -2.2
    # mean = (-1.2 - 0.5 + 1.5 + 0.8 - 2.2) / 5 = -1.6 / 5 = -0.32
    assert loss.item() == pytest.approx(-0.32, abs=1e-6)
    assert clip_fraction.item() == pytest.approx(4 / 5)  # |r - 1| > 0.2 for the first four
    loss.backward()
    # d/dlogp of -r A / 5 is -r A / 5 on the unclipped samples, 0 on the clipped ones.
    expected = torch.tensor([0.0, -0.5 / 5, 1.5 / 5, 0.0, -2.2 / 5])
    torch.testing.assert_close(log_prob.grad, expected)


def test_value_loss_clipping_hand_values() -> None:
    old = torch.tensor([0.0, 0.0])
    returns = torch.tensor([1.0, -1.0])
    new = torch.tensor([0.5, 0.1])
    # sample 0: clipped value 0 + clamp(0.5, +-0.2) = 0.2; errors (0.5-1)^2 = 0.25 and
    #           (0.2-1)^2 = 0.64 -> max 0.64. sample 1: 0.1 is inside, (0.1+1)^2 = 1.21.
    assert value_loss(new, old, returns, clip=0.2).item() == pytest.approx((0.64 + 1.21) / 2)
    assert value_loss(new, old, returns, clip=None).item() == pytest.approx((0.25 + 1.21) / 2)


def test_bound_loss_hand_values() -> None:
    mean = torch.tensor([[1.5, -2.0, 0.5], [0.0, 1.0, -1.0]])
    # row 0: (1.5-1)^2 + (2.0-1)^2 + 0 = 1.25; row 1: all within [-1, 1] -> 0. Mean 0.625.
    assert bound_loss(mean, 1.0).item() == pytest.approx(0.625)


def test_running_norm_matches_numpy(device: str) -> None:
    rng = np.random.default_rng(0)
    norm = RunningNorm(3).to(device)
    batches = [
        rng.normal([1.0, -2.0, 10.0], [0.5, 3.0, 0.01], size=(n, 3)) for n in (7, 1, 100, 33)
    ]
    for b in batches:
        norm.update(torch.as_tensor(b, dtype=torch.float32, device=device))
    data = np.concatenate([b.astype(np.float32).astype(np.float64) for b in batches])
    np.testing.assert_allclose(norm.mean.cpu().numpy(), data.mean(0), rtol=1e-10)
    np.testing.assert_allclose(norm.var.cpu().numpy(), data.var(0), rtol=1e-9)
    assert norm.count.item() == len(data)

    x = torch.tensor([[1.0, -2.0, 10.0], [100.0, -100.0, 10.005]], device=device)
    out = norm(x).cpu()
    expected = (x.cpu().double() - torch.from_numpy(data.mean(0))) / torch.from_numpy(
        np.sqrt(data.var(0) + 1e-8)
    )
    torch.testing.assert_close(out, expected.clamp(-5, 5).float())
    assert out.abs().max().item() == 5.0  # the outliers are clipped

    norm.frozen = True
    norm.update(torch.full((4, 3), 1e3, device=device))
    assert norm.count.item() == len(data)

    restored = RunningNorm(3).to(device)
    restored.load_state_dict(norm.state_dict())
    torch.testing.assert_close(restored(x), norm(x))


def test_learn_std_switch() -> None:
    fixed = ActorCritic(4, 2, actor_hidden=(8,), critic_hidden=(8,), init_std=0.3,
                        learn_std=False)
    learned = ActorCritic(4, 2, actor_hidden=(8,), critic_hidden=(8,), init_std=0.3, learn_std=True)
    assert all(p is not fixed.log_std for p in fixed.parameters())
    assert any(p is learned.log_std for p in learned.parameters())
    for net in (fixed, learned):
        assert "log_std" in net.state_dict()
        torch.testing.assert_close(net.std, torch.full((2,), 0.3))


def test_process_env_step_bootstrap_and_stored_log_probs(device: str) -> None:
    cfg = _small_cfg(gamma=0.9)
    ppo = _make(cfg, device, seed=0, envs=4, steps=1)
    obs = torch.randn(4, 4, device=device)
    actions = ppo.act(obs)
    final_obs = torch.randn(4, 4, device=device)
    final_obs[2] = float("nan")  # rows not timed out may hold anything
    terminated = torch.tensor([True, False, False, True], device=device)
    truncated = torch.tensor([False, True, False, True], device=device)
    rewards = torch.tensor([1.0, 2.0, 3.0, 4.0], device=device)
    ppo.process_env_step(rewards, terminated, truncated, final_obs)

    s = ppo.storage
    v1 = ppo.policy.value(final_obs[1:2]).item()
    # Only env 1 timed out (env 3 was also terminated, which wins).
    torch.testing.assert_close(s.bootstrap[0, :, 0].cpu(),
                               torch.tensor([0.0, 0.9 * v1, 0.0, 0.0]))
    torch.testing.assert_close(s.dones[0].cpu(), torch.tensor([1.0, 1.0, 0.0, 1.0]))
    torch.testing.assert_close(s.rewards[0, :, 0], rewards)
    torch.testing.assert_close(s.actions[0], actions)
    # Normaliser unchanged during the rollout, so re-evaluating reproduces the behaviour policy.
    assert ppo.policy.obs_norm.count.item() == 0
    log_prob, _, value = ppo.policy.evaluate(s.obs[0], s.actions[0])
    torch.testing.assert_close(log_prob, s.log_probs[0])
    torch.testing.assert_close(value, s.values[0])
    with pytest.raises(RuntimeError):
        ppo.process_env_step(rewards, terminated, truncated, final_obs)


def test_state_dict_round_trip(device: str) -> None:
    cfg = _small_cfg(schedule="adaptive", learn_std=True)
    a = _make(cfg, device, seed=1)
    env = BanditVecEnv(64, device, seed=5)
    for _ in range(2):
        _iterate(a, env, 8)
    assert a.policy.obs_norm.count.item() == 2 * 8 * 64  # one update per rollout

    buffer = io.BytesIO()
    torch.save(a.state_dict(), buffer)
    buffer.seek(0)
    b = _make(cfg, device, seed=2)
    b.load_state_dict(torch.load(buffer, weights_only=False))

    obs = 3.0 * torch.randn(32, 4, device=device)
    acts = torch.randn(32, 2, device=device)
    torch.testing.assert_close(b.act_inference(obs), a.act_inference(obs), rtol=0, atol=0)
    for x, y in zip(b.policy.evaluate(obs, acts), a.policy.evaluate(obs, acts), strict=True):
        torch.testing.assert_close(x, y, rtol=0, atol=0)
    assert b.learning_rate == a.learning_rate

    # Continuing from the checkpoint matches continuing the original: this needs the Adam
    # moments, the learning rate and the generator state to have been restored too.
    _iterate(a, BanditVecEnv(64, device, seed=9), 8)
    _iterate(b, BanditVecEnv(64, device, seed=9), 8)
    for (name, p), q in zip(
        a.policy.state_dict().items(), b.policy.state_dict().values(), strict=True
    ):
        torch.testing.assert_close(p, q, msg=name)


def test_adaptive_schedule_lowers_lr_on_large_kl(device: str) -> None:
    cfg = _small_cfg(schedule="adaptive", learning_rate=1e-2, desired_kl=1e-6)
    ppo = _make(cfg, device, seed=0)
    _, stats = _iterate(ppo, BanditVecEnv(64, device, seed=0), 8)
    assert stats["lr"] < 1e-2
    assert ppo.optimizer.param_groups[0]["lr"] == stats["lr"]


def test_ppo_learns_contextual_bandit(device: str) -> None:
    std = 0.3
    cfg = _small_cfg(learning_rate=1e-3, init_std=std)
    ppo = _make(cfg, device, seed=0)
    env = BanditVecEnv(64, device, seed=0)
    history = [_iterate(ppo, env, 8) for _ in range(50)]

    initial_expected = 1.0 / (1.0 + 2.0 * (0.5625 + std**2))  # ~0.434
    best_expected = 1.0 / (1.0 + 2.0 * std**2)  # ~0.847
    assert history[0][0] == pytest.approx(initial_expected, abs=0.05)
    final = sum(r for r, _ in history[-5:]) / 5
    assert final > initial_expected + 0.6 * (best_expected - initial_expected), final
    for _, stats in history:
        assert all(math.isfinite(v) for v in stats.values())

    obs = torch.randn(4096, 4, device=device)
    greedy = env.reward(obs, ppo.act_inference(obs)).mean().item()
    assert greedy > 0.85, greedy


def test_standardized_mix_by_hand_and_scale_free() -> None:
    adv = torch.tensor([[1.0, 100.0], [3.0, 500.0], [2.0, 300.0]])
    # channel 0: mean 2, std 1 -> (-1, 1, 0); channel 1: mean 300, std 200 -> (-1, 1, 0)
    mixed = standardized_mix(adv, torch.tensor([0.25, 0.75]), standardize=True)
    torch.testing.assert_close(mixed, torch.tensor([-1.0, 1.0, 0.0]), atol=1e-6, rtol=0)
    rescaled = adv * torch.tensor([1.0, 1e3])  # a channel's scale does not change its say
    torch.testing.assert_close(standardized_mix(rescaled, torch.tensor([0.25, 0.75]), True),
                               mixed)
    raw = standardized_mix(adv, torch.tensor([0.5, 2.0]), standardize=False)
    torch.testing.assert_close(raw, torch.tensor([200.5, 1001.5, 601.0]))
    one = torch.randn(50, 1)  # one channel of weight 1: exactly the plain standardisation
    flat = one.flatten()
    assert torch.equal(standardized_mix(one, torch.tensor([1.0]), True),
                       (flat - flat.mean()) / (flat.std() + 1e-8))


class TwoRewardBandit(BanditVecEnv):
    """The bandit with a second reward channel on a 50x larger scale: obs-dependent so the
    value heads have something to learn (channel 0: the bandit reward; channel 1:
    50 (obs_0 + 1))."""

    def step(self, actions: torch.Tensor):
        final = self.obs
        obs, r, term, trunc, _ = super().step(actions)
        return obs, torch.stack((r, 50.0 * (final[:, 0] + 1.0)), -1), term, trunc, final


def test_two_channel_ppo_learns_both_value_heads_and_the_policy(device: str) -> None:
    torch.manual_seed(0)
    env = TwoRewardBandit(256, device, seed=1)
    ppo = PPO(_small_cfg(), 4, 2, 256, 8, device, torch.Generator(device=device).manual_seed(0),
              channel_weights=(1.0, 0.0))  # only channel 0 steers the policy
    assert ppo.policy.value(env.obs).shape == (256, 2)
    first = None
    for _ in range(60):
        obs, reward = env.obs, 0.0
        for _ in range(8):
            obs, r, term, trunc, final = env.step(ppo.act(obs))
            ppo.process_env_step(r, term, trunc, final)
            reward += r[:, 0].mean().item() / 8
        ppo.compute_returns(obs)
        stats = ppo.update()
        first = first if first is not None else (reward, stats)
    assert {"value_loss/0", "value_loss/1", "explained_var/0", "explained_var/1"} <= set(stats)
    assert stats["explained_var/1"] > 0.9 and first[1]["explained_var/1"] < 0.5
    assert stats["value_loss/1"] < 0.1 * first[1]["value_loss/1"]
    assert reward > first[0] + 0.1  # the policy still learns channel 0's bandit
