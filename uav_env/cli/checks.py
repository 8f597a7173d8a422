"""Input checks the commands share: optional extras, help text that shows each default once,
quiet native libraries (PyBullet's banner, OMPL's binding leak report), and the resident
memory the benchmark scripts report."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Iterable, Sequence

from uav_env.sim.native import QUIET_ENV, import_pybullet, silence_stderr_at_exit

#: how a source checkout installs an optional extra (the Makefile's own pip line)
INSTALL = ".venv/bin/pip install -c constraints.txt -e '.[{extra}]'"


def resident_mb() -> float:
    """This process's resident memory, MB (Linux ``/proc/self/statm``)."""
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 1e6


def require_extras(planners: Iterable[str]) -> None:
    """Raise ``ValueError`` naming the install command when a planner needs an extra that is
    not installed (the ``ompl_*`` planners need ``ompl``)."""
    wanted = [p for p in planners if p.startswith("ompl_")]
    if not wanted:
        return
    from uav_env.planning.ompl_adapter import ompl_available

    if not ompl_available():
        raise ValueError(
            f"{wanted[0]}: needs the optional 'ompl' extra, which is not installed; in a "
            f"checkout: {INSTALL.format(extra='ompl')}"
        )


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """``(default: X)`` once, and only where it says something: not for flags, empty or
    ``None`` defaults, nor where the help text already names its default; a list or tuple
    as the command line takes it, ``3 5 9 20`` (not ``[3, 5, 9, 20]``)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if (
            "default" in text
            or any(default is x for x in (None, False, argparse.SUPPRESS))
            or (isinstance(default, list) and not default)
            or action.nargs == 0
        ):
            return text
        if isinstance(default, list | tuple):
            shown = " ".join(str(x) for x in default).replace("%", "%%")
            return f"{text} (default: {shown})"
        return super()._get_help_string(action) or text


def quiet_native_libraries(*, at_exit: bool = True) -> None:
    """Import PyBullet without its ``pybullet build time`` banner, here and in the worker
    processes this one spawns (:mod:`uav_env.sim.native`), and, with ``at_exit``,
    drop the report that OMPL's bindings print on standard error at interpreter exit (only
    for a process that is a command line: it silences standard error after the last exit
    handler)."""
    os.environ[QUIET_ENV] = "1"  # the worker processes this one spawns inherit it
    import_pybullet()

    if at_exit:
        silence_stderr_at_exit()


def quiet_unless_verbose(args: Sequence[str], *, at_exit: bool = True) -> list[str]:
    """``args`` without ``--verbose``; quiet native libraries
    (:func:`quiet_native_libraries`) unless it was there, in which case PyBullet is
    imported at once with its banner, and the banner and OMPL's exit report show in the
    workers too, whatever the environment said."""
    if "--verbose" in args:
        os.environ.pop(QUIET_ENV, None)
        import_pybullet()
        return [a for a in args if a != "--verbose"]
    quiet_native_libraries(at_exit=at_exit)
    return list(args)


def run_script(main: Callable[[list[str]], object]) -> int:
    """Run a script's ``main`` on the command line's arguments as ``uav-formation`` runs its
    commands: quiet by default, ``--verbose`` (anywhere on the line) shows PyBullet's banner
    and OMPL's exit report. Returns ``main``'s exit status (``None``: 0)."""
    status = main(quiet_unless_verbose(sys.argv[1:]))
    return int(status) if isinstance(status, int) else 0


__all__ = [
    "INSTALL",
    "HelpFormatter",
    "quiet_native_libraries",
    "quiet_unless_verbose",
    "require_extras",
    "run_script",
]
