"""Local cooperative control (paper §3.2–3.3): force laws, dual-mode switching, topology and
formation shapes, as pure functions over arrays.

Used by the env's virtual leader (:mod:`uav_env.guidance`) and the scripted baseline
(:mod:`baselines`), so each law lives once. It may import :mod:`uav_env.config` only.
"""
