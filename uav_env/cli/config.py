"""Print the resolved configuration tree: every parameter with its value, doc, unit and the
paper's symbol and section.

    uav-formation config --dump                                  # the defaults
    uav-formation config --dump --config run.yaml --set planner.n_max=3000 --out resolved.yaml

The output is YAML; loading it (``--config resolved.yaml``) gives the same configuration.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uav_env.config import dump_config, load_config, override, parse_set_items


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="uav-formation config", description=__doc__.splitlines()[0])
    ap.add_argument("--dump", action="store_true", help="print the resolved tree as YAML")
    ap.add_argument("--config", default=None, help="YAML/JSON overrides of the defaults")
    ap.add_argument(
        "--set",
        dest="sets",
        action="append",
        default=[],
        metavar="GROUP.FIELD=VALUE",
        help="override one field (repeatable), applied after --config",
    )
    ap.add_argument("--out", default=None, help="write the YAML to this file instead")
    args = ap.parse_args(argv)
    if not args.dump:
        ap.error("nothing to do: pass --dump")
    try:
        cfg = load_config(args.config)
        cfg = override(cfg, parse_set_items(args.sets), where="--set: ")
    except ValueError as exc:
        ap.error(str(exc))
    text = dump_config(cfg)
    if args.out is None:
        sys.stdout.write(text)
    else:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
