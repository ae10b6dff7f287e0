"""A user's own controllers: ``module:Class`` references and the ``ecosim.controllers`` group.

``learning.make`` accepts three kinds of method name:

* a registered name (``irc``, ``mc``, ``random``, ...);
* ``"module:Class"``: any importable module and a class in it that subclasses
  :class:`learning.Controller` (``"mypkg.policies:Greedy"``);
* the name of an entry point in the group ``ecosim.controllers`` of an installed package,
  whose value is such a ``module:Class`` (in the package's ``pyproject.toml``)::

      [project.entry-points."ecosim.controllers"]
      greedy = "mypkg.policies:Greedy"

Whichever way it is found, the class is then checked the same way, and
:func:`learning.check_controller` tells its author what is wrong with it.
"""

from __future__ import annotations

import importlib
import re
from importlib import metadata as _md
from typing import TYPE_CHECKING

from learning.errors import UnknownMethodError

if TYPE_CHECKING:  # pragma: no cover
    from learning.controller import Controller

__all__ = ["ENTRY_POINT_GROUP", "class_reference", "entry_point_names", "is_reference", "resolve"]

ENTRY_POINT_GROUP = "ecosim.controllers"
_REF = re.compile(r"^[A-Za-z_][\w]*(\.[A-Za-z_][\w]*)*:[A-Za-z_][\w]*(\.[A-Za-z_][\w]*)*$")


def is_reference(name: str) -> bool:
    """True for a ``module:Class`` reference (``"mypkg.policies:Greedy"``)."""
    return ":" in name


def _entry_points() -> dict[str, str]:
    return {ep.name: ep.value for ep in _md.entry_points(group=ENTRY_POINT_GROUP)}


def entry_point_names() -> list[str]:
    """Names of the controllers installed under the ``ecosim.controllers`` entry points."""
    return sorted(_entry_points())


def class_reference(cls: type) -> str:
    """``module:QualName`` of a class, the string :func:`resolve` turns back into it."""
    return f"{cls.__module__}:{cls.__qualname__}"


def resolve(name: str) -> type[Controller] | None:
    """The class behind a ``module:Class`` reference or an entry-point name; None otherwise.

    Raises:
        UnknownMethodError: the reference is malformed, its module cannot be imported, the
            class is missing, or it is not a :class:`learning.Controller` subclass; the
            message says which and how to fix it.
    """
    from learning.controller import Controller

    origin = name
    if not is_reference(name):
        ref = _entry_points().get(name)
        if ref is None:
            return None
        origin = f"{name} (entry point {ref!r} in group {ENTRY_POINT_GROUP!r})"
        name = ref
    if not _REF.match(name):
        raise UnknownMethodError(
            f"{origin!r}: expected 'module:Class', e.g. 'mypkg.policies:Greedy'")
    module_name, _, qualname = name.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise UnknownMethodError(
            f"{origin}: cannot import module {module_name!r} ({exc}); put its folder on "
            f"PYTHONPATH, run from the folder that holds it, or install its package") from None
    obj = module
    for part in qualname.split("."):
        obj = getattr(obj, part, None)
        if obj is None:
            raise UnknownMethodError(
                f"{origin}: module {module_name!r} has no {qualname!r} "
                f"(it defines: {', '.join(n for n in dir(module) if not n.startswith('_'))})")
    if not (isinstance(obj, type) and issubclass(obj, Controller)):
        raise UnknownMethodError(
            f"{origin}: expected a subclass of learning.Controller (got {obj!r}); "
            f"write `class {qualname.split('.')[-1]}(learning.Controller): ...` "
            f"(see docs/controllers.md)")
    return obj
