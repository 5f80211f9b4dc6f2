"""On-policy RL: PPO learner, actor-critic networks, rollout storage, observation normaliser."""

from motionprior.rl.networks import ActorCritic, mlp
from motionprior.rl.normalizer import RunningNorm
from motionprior.rl.ppo import PPO, PPOConfig
from motionprior.rl.storage import RolloutStorage

__all__ = ["PPO", "ActorCritic", "PPOConfig", "RolloutStorage", "RunningNorm", "mlp"]
