"""learning: rough sets (§2-3), policies (Eq. 24, 35), the Controller protocol and methods.

A leaf package: it imports numpy and pandas (and pyarrow, pandas's Parquet engine, for
the ethogram files both testbeds write) and knows nothing of SimPy, towers or cameras.
The methods (``learning.random_controller``, ``learning.baselines``,
``learning.methods``) are imported when :func:`make` or another registry look-up first
needs them, so ``import learning`` (and its records) stays without pandas.
"""

from learning.checkpoint import CheckpointError
from learning.controller import Controller, Params, make, method_class, method_names, register
from learning.checker import ControllerCheckError, check_controller
from learning.errors import EcosimError, ParameterError, UnknownMethodError
from learning.ethogram import CORE_COLUMNS, Ethogram, EthogramRecorder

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
