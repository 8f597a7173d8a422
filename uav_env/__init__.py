"""uav_env: multi-UAV formation flight in cluttered 3D cities (PettingZoo, PyBullet)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # imported on first use below
    from uav_env.vector import make_vector_env

__version__ = "0.1.0"


def __getattr__(name: str) -> object:
    """``uav_env.make_vector_env``, imported on first use (``import uav_env`` stays light)."""
    if name == "make_vector_env":
        from uav_env.vector import make_vector_env

        return make_vector_env
    raise AttributeError(f"module 'uav_env' has no attribute {name!r}")


__all__ = ["__version__", "make_vector_env"]
