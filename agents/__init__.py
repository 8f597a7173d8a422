"""Learned policies and their training (stable-baselines3, the ``clients`` or ``rl`` extra).

* :mod:`agents.vec_env` — :class:`~agents.vec_env.FormationVecEnv`, a native SB3 ``VecEnv``
  of one row per UAV over B teams of ``urban_formation_v2`` (finished UAVs masked); its lanes
  and scenario sources in :mod:`agents.lanes`.
* :mod:`agents.batched` — :class:`~agents.batched.BatchedVecEnv`, the same rows over the
  batched vector env (:func:`uav_env.make_vector_env`); :mod:`agents.torchrl_env` —
  :class:`~agents.torchrl_env.FormationTorchEnv`, that env for TorchRL (the ``clients`` extra).
* :mod:`agents.curriculum` — random cities of graded size and density, then ``paper_urban``.
* :mod:`agents.training` — :class:`~agents.training.MaskedPPO` and
  :func:`~agents.training.train` (PPO from scratch, or residual PPO on the hierarchical
  controller), checkpoints and resume; :mod:`agents.plots` the learning curve.
* :mod:`agents.ppo` — a trained model as a policy of the evaluation harness.

Imports ``uav_env`` and ``baselines``, never the other way round; only the command line
(:mod:`uav_env.cli`) imports this package, lazily.
"""
