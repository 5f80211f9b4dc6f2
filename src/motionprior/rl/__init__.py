"""On-policy RL: a generic PPO learner, actor-critic networks, rollout storage."""

from motionprior.rl.networks import ActorCritic
from motionprior.rl.ppo import PPO, PPOConfig
from motionprior.rl.storage import RolloutStorage

__all__ = ["PPO", "ActorCritic", "PPOConfig", "RolloutStorage"]
