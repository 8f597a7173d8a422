"""Scripted policies built on :mod:`uav_env` (imports only ``uav_env``).

Planned here: the paper's hierarchical controller — improved-APF formation control with the
virtual leader and dual-mode switching — as a policy for ``urban_formation_v1``. Its force
laws already live in :mod:`uav_env.control.forces`, shared with the environment's virtual leader.
Nothing is implemented in this package yet.
"""
