"""learning: rough sets (§2-3), policies (Eq. 24, 35), the Controller protocol and methods.

A leaf package: it imports numpy and pandas (and pyarrow, pandas's Parquet engine, for
the ethogram files both testbeds write) and knows nothing of SimPy, towers or cameras.
"""

from learning import random_controller as _random_controller  # noqa: F401  (registers "random")
from learning import baselines as _baselines  # noqa: F401  (registers gradient_bandit q_learning sarsa ac_td mc_wis)
from learning.checkpoint import CheckpointError
from learning.controller import Controller, Params, make, method_class, method_names, register
from learning.checker import ControllerCheckError, check_controller
from learning.errors import EcosimError, ParameterError, UnknownMethodError
from learning.ethogram import CORE_COLUMNS, Ethogram, EthogramRecorder
from learning import methods as _methods  # noqa: F401,E402  (registers irc rcrc ac acrc mc toe eoe)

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
