"""``uav-formation``: one command for the project's entry points.

    uav-formation demo [...]                       # = python -m scripts.demo
    uav-formation plan [...]                       # = python -m scripts.plan
    uav-formation experiment planners|ablation ... # = python -m scripts.experiment
    uav-formation bench-world|bench-planners|bench-env [...]

Each subcommand forwards its remaining arguments to the script; ``--help`` works on each.
"""

from __future__ import annotations

import importlib
import sys

COMMANDS = {
    "demo": "scripts.demo",
    "plan": "scripts.plan",
    "experiment": "scripts.experiment",
    "bench-world": "scripts.bench_world",
    "bench-planners": "scripts.bench_planners",
    "bench-env": "scripts.bench_env",
}


def main(argv: list[str] | None = None) -> int:
    """Dispatch ``argv[0]`` to its script's ``main``; return the exit status."""
    args = sys.argv[1:] if argv is None else argv
    if not args or args[0] in ("-h", "--help") or args[0] not in COMMANDS:
        print(__doc__.strip())
        if args and args[0] not in ("-h", "--help"):
            print(f"\nunknown command {args[0]!r}; known: {', '.join(COMMANDS)}")
            return 2
        return 0 if args else 2
    module = importlib.import_module(COMMANDS[args[0]])
    sys.argv = [f"uav-formation {args[0]}", *args[1:]]
    status = module.main()  # each script's argparse reads the sys.argv set above
    return int(status or 0)


if __name__ == "__main__":
    raise SystemExit(main())
