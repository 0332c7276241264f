"""The lazy public names of a package (PEP 562): one ``__getattr__`` and ``__dir__`` for every package
of parawrist that loads its names at their first use, so that a command imports only what it uses.

Only ``importlib`` is imported here: ``import parawrist`` stays light.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["lazy_names"]


def lazy_names(package: str, table: Mapping[str, str], namespace: dict[str, Any]
               ) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` of the package ``package`` whose public names ``table`` maps to the
    relative module that defines each (``".forward"``; a name whose module is ``"." + name`` is that
    module itself); a name is imported at its first use and then kept in ``namespace`` (the package's
    ``globals()``), and ``dir()`` lists the names loaded and those still to load."""

    def __getattr__(name: str) -> object:
        module = table.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        mod = importlib.import_module(module, package)
        value = mod if module == "." + name else getattr(mod, name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(table))

    return __getattr__, __dir__
