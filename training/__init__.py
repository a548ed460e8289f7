"""Gym environments and training entry points (SAC through stable-baselines3, PGPE)."""

from .envs import register_envs

register_envs()
