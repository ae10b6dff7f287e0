"""learning: rough sets (§2-3), policies (Eq. 24, 35), the Controller protocol and methods.

A leaf package: it imports numpy and pandas (and pyarrow, pandas's Parquet engine, for
the ethogram files both testbeds write) and knows nothing of SimPy, towers or cameras.
The names below are imported at their first use, and the methods
(``learning.random_controller``, ``learning.baselines``, ``learning.methods``) when
:func:`make` or another registry look-up first needs them: a process that needs only
one submodule imports only that one (the run's writer: ``learning.records``, numpy and
pyarrow, no pandas).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__all__ = [
    "CORE_COLUMNS",
    "Controller",
    "CheckpointError",
    "ControllerCheckError",
    "EcosimError",
    "Ethogram",
    "EthogramRecorder",
    "ParameterError",
    "Params",
    "UnknownMethodError",
    "check_controller",
    "make",
    "method_class",
    "method_names",
    "register",
]

if TYPE_CHECKING:  # pragma: no cover
    from learning.checker import ControllerCheckError, check_controller
    from learning.checkpoint import CheckpointError
    from learning.controller import Controller, Params, make, method_class, method_names, register
    from learning.errors import EcosimError, ParameterError, UnknownMethodError
    from learning.ethogram import CORE_COLUMNS, Ethogram, EthogramRecorder

# Imported on first use: the Controller protocol and the checker bring numpy.random and
# hashlib, ~90 M instructions of the run's writer's start-up that it would never use.
_LAZY = {
    "CORE_COLUMNS": "learning.ethogram",
    "CheckpointError": "learning.checkpoint",
    "Controller": "learning.controller",
    "ControllerCheckError": "learning.checker",
    "EcosimError": "learning.errors",
    "Ethogram": "learning.ethogram",
    "EthogramRecorder": "learning.ethogram",
    "ParameterError": "learning.errors",
    "Params": "learning.controller",
    "UnknownMethodError": "learning.errors",
    "check_controller": "learning.checker",
    "make": "learning.controller",
    "method_class": "learning.controller",
    "method_names": "learning.controller",
    "register": "learning.controller",
}


def __getattr__(name: str) -> Any:
    import importlib
    import importlib.util

    module = _LAZY.get(name)
    if module is None:
        # a submodule (``learning.methods``, ``learning.roughsets``), as a bare ``import
        # learning`` used to give by importing them all: imported now, on first use
        if name.startswith("_") or importlib.util.find_spec(f"learning.{name}") is None:
            raise AttributeError(f"module 'learning' has no attribute {name!r}")
        return importlib.import_module(f"learning.{name}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value
