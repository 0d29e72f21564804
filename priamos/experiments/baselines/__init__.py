"""Baselines for `priamos compare`: behaviour cloning, DAgger and PPO, each a small module."""
