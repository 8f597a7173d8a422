"""Run the demo and put its picture and metric table at the top of the README.

    python scripts/update_readme.py            # runs `uav-formation demo --out docs/demo`
    python scripts/update_readme.py --no-run   # only rewrites the README from docs/demo/

The README's block between the ``demo:start`` / ``demo:end`` markers is replaced by the top
view of the flight (``docs/demo/trajectories_top.png``), the GIF's link and the table
``docs/demo/summary.md`` the demo wrote, so the README shows what the shipped defaults
produce. The demo plans afresh (``mission.cache_dir=''``: no path from the on-disk cache), so
that its wall time is planning and flight, as on a first run; the flight is the same either
way. ``tests/test_readme.py`` checks that the two agree.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DEMO = ROOT / "docs" / "demo"
BLOCK = re.compile(r"(<!-- demo:start[^>]*-->\n)(.*?)(<!-- demo:end -->)", re.S)
KEEP = ("trajectories_top.png", "summary.md", "summary.json")


def demo_block(folder: Path = DEMO) -> str:
    """The README block of the demo's results in ``folder``."""
    summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    table = (folder / "summary.md").read_text(encoding="utf-8").strip()
    rel = folder.relative_to(ROOT).as_posix()
    return (
        f"![The 5-UAV formation flying paper_urban]({rel}/trajectories_top.png)\n\n"
        f"`make demo` on the shipped defaults: {summary['policy']} controller, "
        f"{summary['num_uavs']} UAVs on `{summary['scenario']}`, global path "
        f"{summary['path_length_m']} m by DASRRT\\*:\n\n{table}\n"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-run", action="store_true", help="do not run the demo first")
    args = ap.parse_args(argv)
    if not args.no_run:
        from uav_env.cli import demo

        argv = ["--out", str(DEMO), "--gif-every", "0", "--set", "mission.cache_dir=''"]
        status = demo.main(argv)
        for f in DEMO.iterdir():  # keep what the README shows, nothing bulky
            if f.name not in KEEP:
                f.unlink()
        if status != 0:
            print("the demo's mission failed; the README shows it as it is")
    text = README.read_text(encoding="utf-8")
    if not BLOCK.search(text):
        print(f"{README}: no demo:start / demo:end markers", file=sys.stderr)
        return 2
    README.write_text(BLOCK.sub(lambda m: m[1] + demo_block() + m[3], text), encoding="utf-8")
    print(f"updated {README} from {DEMO}/")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
