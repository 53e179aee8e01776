"""Package exports imported on first use (PEP 562), so that importing one light module
of a package (for a CLI's ``--help``) does not load Drake and torch."""

from __future__ import annotations

import importlib
from collections.abc import Callable


def lazy_exports(package: str, exports: dict[str, str]) -> Callable[[str], object]:
    """The module ``__getattr__`` of `package` that imports each name of `exports`
    (name -> module) when it is first asked for."""

    def __getattr__(name: str):
        if name not in exports:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(exports[name]), name)

    return __getattr__
