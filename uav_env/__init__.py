"""uav_env: multi-UAV formation flight in cluttered 3D cities (PettingZoo, PyBullet)."""

from __future__ import annotations

__version__ = "0.1.0"
