"""Run the benchmarks: ``python -m benchmarks [section ...]`` (default: all sections).

Each section prints its figures and the ratios against baselines measured in
the same run.  ``--json FILE`` also writes every row to FILE.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys

SECTIONS = {
    "kinematics": "benchmarks.kinematics",
    "ann": "benchmarks.ann",
    "workspace": "benchmarks.workspace",
    "reach": "benchmarks.reach",
    "dynamics": "benchmarks.dynamics",
    "single": "benchmarks.single",
    "optimize": "benchmarks.optimize",
    "fuzzy": "benchmarks.fuzzy",
    "sentry": "benchmarks.sentry",
    # "module:function" runs that function of the module instead of its run()
    "sentry_robustness": "benchmarks.sentry:robustness",
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__)
    ap.add_argument("sections", nargs="*", choices=[[], *SECTIONS], default=[], help="sections to run")
    ap.add_argument("--json", metavar="FILE", help="also write the rows as JSON")
    ap.add_argument("--quick", action="store_true", help="smaller problem sizes (a smoke run)")
    args = ap.parse_args(argv)
    names = args.sections or list(SECTIONS)
    rows = {}
    for name in names:
        print(f"== {name}", flush=True)
        modname, _, func = SECTIONS[name].partition(":")
        mod = importlib.import_module(modname)
        rows[name] = getattr(mod, func or "run")(quick=args.quick)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
