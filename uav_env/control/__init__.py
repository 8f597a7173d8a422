"""Local cooperative control (paper §3.2–3.3): force laws, dual-mode switching, topology and
formation shapes, as pure functions over arrays.

Used by the env's virtual leader (:mod:`uav_env.guidance`) and the scripted baseline
(:mod:`baselines`), so each law lives once. It may import :mod:`uav_env.config` only.

* :mod:`~uav_env.control.forces` — obstacle (improved APF), inter-UAV barrier, consensus;
* :mod:`~uav_env.control.switching` — complexity η, adaptive weights, the mode rule, the
  Mode 2 attraction and the total force;
* :mod:`~uav_env.control.topology` — the consensus graph ``A`` and leader weights ``H``;
* :mod:`~uav_env.control.formation` — formation shapes (the offsets ``d_i``);
* :mod:`~uav_env.control.checks` — the array checks all of them share.
"""
