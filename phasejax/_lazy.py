"""A package's names imported on first use (PEP 562), so that importing the package stays light."""

from __future__ import annotations

import importlib


def lazy_attributes(package: str, table: dict[str, str], namespace: dict):
    """`__getattr__` and `__dir__` for the module `package` (its `namespace`, `globals()`), where
    `table` maps each name loaded on first use to the module that defines it (relative to `package`)."""

    def __getattr__(name: str):
        if name in table:
            return getattr(importlib.import_module(table[name], package), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__():
        return sorted(set(namespace) | set(table))

    return __getattr__, __dir__
