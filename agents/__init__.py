"""Learned policies (PPO with stable-baselines3), training and the evaluation harness.

Imports ``uav_env`` and ``baselines``, never the other way round. Nothing is implemented in
this package yet.
"""
