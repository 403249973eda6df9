"""Reinforcement-learning baselines (install the `rl` extra)."""
