"""PyBullet imported without its build banner when the command line asks for quiet.

PyBullet's C code prints ``pybullet build time: …`` on standard output when the module is
first imported, and OMPL's bindings print a report of "leaked" functions on standard error
when the interpreter exits. A quiet command line (every ``uav-formation`` command without
``--verbose``) sets the environment variable :data:`QUIET_ENV` to ``"1"``; the worker
processes it spawns inherit it, so their imports and exits are quiet too.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import sys
from collections.abc import Iterator
from types import ModuleType
from typing import Any

#: set to "1" to import PyBullet without its banner (inherited by spawned workers)
QUIET_ENV = "UAV_FORMATION_QUIET"


@contextlib.contextmanager
def native_output_to_devnull() -> Iterator[None]:
    """Silence file descriptors 1 and 2 (what C code prints) for the block."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            os.dup2(null.fileno(), 2)
            yield
    finally:
        for fd, copy in zip((1, 2), saved, strict=True):
            os.dup2(copy, fd)
            os.close(copy)


def import_pybullet() -> ModuleType:
    """The ``pybullet`` module; its first import is silenced when :data:`QUIET_ENV` is "1"."""
    if os.environ.get(QUIET_ENV) == "1" and "pybullet" not in sys.modules:
        with native_output_to_devnull():
            import pybullet
    import pybullet

    return pybullet


class LazyPyBullet:
    """Stands for the ``pybullet`` module and imports it (:func:`import_pybullet`) at the
    first attribute read, so a module that binds ``p = LazyPyBullet()`` can be imported
    (a command's ``--help``, a script's argument checks) before the command line says
    whether to be quiet. The first read copies the module's attributes onto the instance:
    later reads are plain attribute look-ups, as fast as the module's own."""

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):  # copy, pickle and introspection probes: not pybullet's
            raise AttributeError(name)
        self.__dict__.update(vars(import_pybullet()))
        return self.__dict__[name] if name in self.__dict__ else super().__getattribute__(name)


def silence_stderr_at_exit() -> None:
    """Send standard error to /dev/null after the last exit handler (it is registered
    first, so it runs last), before the interpreter's finalisation prints OMPL's report."""

    def _silence() -> None:
        sys.stderr.flush()
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)

    atexit.register(_silence)
