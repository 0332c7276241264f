"""``python -m studies NAME [--quick] [--json]`` runs one study; ``python -m studies --list`` lists them."""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence

from . import STUDIES


def main(argv: Sequence[str] | None = None) -> int:
    """Dispatch to one study's ``main``; ``--list`` prints the names; ``--all`` runs every study in turn."""
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help"):
        print(__doc__)
        print("names: " + ", ".join(STUDIES))
        return 0 if args else 2
    if args[0] == "--list":
        for name, (_, what, where) in STUDIES.items():
            print(f"{name:22s} {what}  [{where}]")
        return 0
    if args[0] == "--all":
        rc = 0
        for name in STUDIES:
            print(f"\n# {name}", flush=True)
            rc |= importlib.import_module(STUDIES[name][0]).main(args[1:])
        return rc
    name = args[0]
    if name not in STUDIES:
        print(f"studies: unknown study {name!r}; choose one of {', '.join(STUDIES)}", file=sys.stderr)
        return 2
    return int(importlib.import_module(STUDIES[name][0]).main(args[1:]))


if __name__ == "__main__":
    sys.exit(main())
