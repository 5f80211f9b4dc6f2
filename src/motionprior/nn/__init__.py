"""Building blocks shared by the learners: MLPs and a running normaliser (no RL, no AMP)."""
