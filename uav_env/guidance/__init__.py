"""Guidance: the mission (scene, world, global path and its cache) and the virtual leader that
flies the path and picks the local target (paper §3.1 output, §3.3.1–3.3.2).

It may import :mod:`uav_env.config`, :mod:`uav_env.sim`, :mod:`uav_env.scenario`,
:mod:`uav_env.planning` and :mod:`uav_env.control`.
"""
