"""The ``uav-formation`` command: thin entry points over :mod:`uav_env` (and, for policies,
:mod:`baselines` and :mod:`agents`). The only place that prints, exits or parses arguments.
"""
