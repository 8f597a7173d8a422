"""Learned policies: PPO with stable-baselines3 (:mod:`agents.ppo`), trained on
``urban_formation_v1`` and flown through the evaluation harness like the scripted controllers.

Imports ``uav_env`` (and may import ``baselines``), never the other way round; only the
command line (:mod:`uav_env.cli`) imports this package, lazily. :mod:`agents.ppo` needs the
``clients`` extra.
"""
