"""AMP training: the Trainer (PPO + adversarial prior + weighting), its configuration, the
run loop with checkpoints and provenance, and checkpoint loading for evaluation."""
