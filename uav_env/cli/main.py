"""``uav-formation``: one command for the project's entry points.

    uav-formation config --dump [...]              # uav_env.cli.config
    uav-formation demo [...]                       # uav_env.cli.demo
    uav-formation fly [...]                        # uav_env.cli.fly
    uav-formation plan [...]                       # uav_env.cli.plan
    uav-formation experiment planners|ablation|report ...   # uav_env.cli.experiment
    uav-formation experiment formation table7|table8|generalisation ...   # uav_env.cli.formation
    uav-formation evaluate [...]                   # uav_env.cli.evaluate
    uav-formation import-city INPUT... --out city.yaml [...]   # uav_env.cli.import_city
    uav-formation train [...]                      # uav_env.cli.train (PPO, agents.ppo)
    uav-formation bench-world|bench-planners|bench-env [...]   # scripts/bench_*.py

Each subcommand forwards its remaining arguments to its module's ``main``; ``--help`` works
on each. The benchmarks are scripts of a source checkout (``scripts/bench_*.py``), run from
there. Quiet by default: PyBullet's ``build time`` banner and the report OMPL's bindings print
at exit are dropped; ``--verbose`` (anywhere on the line) shows them.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

COMMANDS = {
    "config": "uav_env.cli.config",
    "demo": "uav_env.cli.demo",
    "fly": "uav_env.cli.fly",
    "evaluate": "uav_env.cli.evaluate",
    "plan": "uav_env.cli.plan",
    "experiment": "uav_env.cli.experiment",
    "import-city": "uav_env.cli.import_city",
    "train": "uav_env.cli.train",
}
#: benchmark subcommands -> scripts of the checkout (not installed: they are not a package)
BENCHMARKS = {
    "bench-world": "bench_world.py",
    "bench-planners": "bench_planners.py",
    "bench-env": "bench_env.py",
}
#: subcommands of a subcommand -> their modules (``experiment formation …``)
NESTED = {("experiment", "formation"): "uav_env.cli.formation"}
SCRIPTS_DIR = Path(__file__).resolve().parents[2] / "scripts"


def subcommands() -> list[list[str]]:
    """Every command line prefix the dispatcher runs (``["demo"]``, ``["bench-env"]``,
    ``["experiment", "formation"]``, …), in the order of :data:`COMMANDS`,
    :data:`BENCHMARKS`, :data:`NESTED`."""
    return [[c] for c in COMMANDS] + [[b] for b in BENCHMARKS] + [list(k) for k in NESTED]


def main(argv: list[str] | None = None) -> int:
    """Dispatch ``argv[0]`` to its script's ``main``; return the exit status."""
    from uav_env.cli.checks import quiet_unless_verbose

    args = quiet_unless_verbose(sys.argv[1:] if argv is None else argv, at_exit=argv is None)
    known = [*COMMANDS, *BENCHMARKS]
    if not args or args[0] in ("-h", "--help") or args[0] not in known:
        print(__doc__.strip())
        if args and args[0] not in ("-h", "--help"):
            print(f"\nunknown command {args[0]!r}; known: {', '.join(known)}")
            return 2
        return 0 if args else 2
    sys.argv = [f"uav-formation {args[0]}", *args[1:]]
    if args[0] in BENCHMARKS:
        script = SCRIPTS_DIR / BENCHMARKS[args[0]]
        if not script.is_file():
            print(f"uav-formation {args[0]}: needs a source checkout ({script} not found)")
            return 2
        # imported as scripts.<name> (not run as a file): its functions pickle, so the
        # benchmarks' worker processes can run them
        root = str(SCRIPTS_DIR.parent)
        if root not in sys.path:
            sys.path.insert(0, root)
        bench = importlib.import_module(f"scripts.{script.stem}")
        return int(bench.main() or 0)
    nested = next((k for k in NESTED if tuple(args[: len(k)]) == k), None)
    if nested is not None:
        sys.argv = [f"uav-formation {' '.join(nested)}", *args[len(nested) :]]
        module = importlib.import_module(NESTED[nested])
    else:
        module = importlib.import_module(COMMANDS[args[0]])
    status = module.main()  # each command's argparse reads the sys.argv set above
    return int(status or 0)


if __name__ == "__main__":
    raise SystemExit(main())
