"""The learner: PPO, the networks (coordination, understanding), a policy built from its settings and loaded from a checkpoint."""
