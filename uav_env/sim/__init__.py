"""The simulator: collision world (PyBullet DIRECT), geometry, UAV dynamics and sensing.

It knows no reward, no task and no controller. It may import :mod:`uav_env.config` and
:mod:`uav_env.scenario` only.
"""
