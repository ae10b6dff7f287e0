"""A user's own code (``controller.method: "mypkg.policies:Greedy"``) wherever runs happen.

Two things make a ``module:Class`` that is not an installed package work:

* :func:`add_search_paths`: the command adds the current folder and the scenario file's
  folder to ``sys.path`` (as ``python -m`` or ``python script.py`` would), so a module
  beside the scenario is found.
* :class:`ecosim.sweep.shipping.ShipModules`: a Dask worker plugin that carries the
  source of those modules to every worker of a sweep, present and future, local or
  remote (``--scheduler``): each worker writes them under its local directory and puts
  that folder first on its
  ``sys.path``.  Modules of installed packages (``site-packages``, e.g. entry points of
  ``ecosim.controllers``) are not shipped: they must be installed on the workers too.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

__all__ = ["add_search_paths"]


def add_search_paths(scenario_file: str | Path | None = None) -> None:
    """Put the current folder and ``scenario_file``'s folder on ``sys.path`` (once each)."""
    dirs = [Path.cwd()]
    if scenario_file is not None:
        dirs.append(Path(scenario_file).resolve().parent)
    for d in dirs:
        s = str(d)
        if s not in sys.path:
            sys.path.append(s)  # after site-packages: never shadows an installed package
    importlib.invalidate_caches()


