"""The learning task on top of the simulator: the observation layout (encode / decode),
rewards, formation metrics and episode recording.

It may import :mod:`uav_env.config` and :mod:`uav_env.sim`.
"""
