"""Ship a user's modules (``module:Class`` controllers) to the Dask workers of a sweep.

See :mod:`ecosim.usercode`: a module that is not an installed package is carried, as
source, to every worker (present and future, local or behind ``--scheduler``) by a worker
plugin, which writes it under the worker's local directory and puts that folder first
on the worker's ``sys.path``.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import sys
import sysconfig
from importlib import metadata as _md
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

__all__ = ["ShipModules", "module_files", "ship_to_workers"]


def _installed_roots() -> list[Path]:
    paths = sysconfig.get_paths()
    return [Path(paths[k]).resolve() for k in ("purelib", "platlib", "stdlib") if k in paths]


def module_files(references: Iterable[str]) -> dict[str, bytes]:
    """Source files of the top-level modules behind ``module:Class`` references.

    Returns ``relative path -> bytes`` (a package's whole folder of ``.py`` files, or one
    module file); modules of installed packages and unknown modules are left out (the run
    reports an unknown module itself).
    """
    files: dict[str, bytes] = {}
    refs = [ref for ref in references if ":" in ref]  # a built-in method name ships nothing
    if not refs:
        return files  # (and costs nothing: reading every distribution's files takes ~0.5 s)
    installed = _installed_roots()
    distributed = _md.packages_distributions()  # top-level names of installed packages
    for ref in refs:
        top = ref.partition(":")[0].split(".")[0]
        if top in distributed or top in sys.builtin_module_names:
            continue  # installed (editable installs too): the workers must have it as well
        try:
            spec = importlib.util.find_spec(top)
        except (ImportError, ValueError):
            continue
        if spec is None:
            continue
        if spec.submodule_search_locations:  # a package (or a namespace package): its .py files
            pkg = Path(next(iter(spec.submodule_search_locations))).resolve()
            if any(root == pkg or root in pkg.parents for root in installed):
                continue
            for path in sorted(pkg.rglob("*.py")):
                if "__pycache__" not in path.parts:
                    files[path.relative_to(pkg.parent).as_posix()] = path.read_bytes()
        elif spec.origin and spec.origin.endswith(".py"):
            origin = Path(spec.origin).resolve()
            if not any(root in origin.parents for root in installed):
                files[origin.name] = origin.read_bytes()
    return files


class ShipModules(WorkerPlugin):
    """Worker plugin: write ``files`` under the worker's local directory, import from there.

    Args:
        files: ``relative path -> source bytes`` (:func:`module_files`).
    """

    def __init__(self, files: dict[str, bytes]) -> None:
        self.files = dict(files)
        blob = b"".join(k.encode() + b"\0" + v for k, v in sorted(self.files.items()))
        self.digest = hashlib.sha256(blob).hexdigest()[:16]
        self.name = f"ecosim-user-code-{self.digest}"

    def setup(self, worker: Any) -> None:
        root = Path(getattr(worker, "local_directory", None) or os.getcwd()) / self.name
        for rel, data in self.files.items():
            path = root / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)
        if str(root) not in sys.path:
            sys.path.insert(0, str(root))
        importlib.invalidate_caches()


def ship_to_workers(client: Any, references: Iterable[str]) -> list[str]:
    """Register :class:`ShipModules` for the user modules behind ``references``.

    Returns the shipped file names (empty when every module is installed or built in).
    """
    files = module_files(references)
    if files:
        client.register_plugin(ShipModules(files))
    return sorted(files)
