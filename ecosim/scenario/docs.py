"""``docs/scenarios.md``, generated from the schema so the reference never drifts.

Regenerate with ``ecosim docs`` or ``python -m ecosim.scenario.docs``; a
test fails when the committed file differs from :func:`render_markdown`.
"""

from __future__ import annotations

import inspect
import json
import sys
import types
import typing
from pathlib import Path
from typing import Any, Callable, cast

from pydantic import BaseModel
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined

from ecosim.scenario.schema import Scenario
from learning.records import atomic_write_text

__all__ = ["DOCS_PATH", "render_markdown", "write"]

DOCS_PATH = Path(__file__).resolve().parents[2] / "docs" / "scenarios.md"

_HEADER = """\
# Scenario reference

<!-- Generated from ecosim/scenario/schema.py by `ecosim docs`; do not edit by hand. -->

A scenario is a YAML file; every key has a default, so a minimal scenario is a few lines:

```yaml
name: my-storm
seed: 7
duration: 300
storms: {rate: 0.02}
controller: {method: irc, params: {beta: 0.1, alpha: 0.1}}
```

Check a file with `ecosim validate FILE` (`--print` shows it resolved, with every default);
run it with `ecosim run FILE`. Any key can be overridden on the command line with
`--set KEY.PATH=VALUE` (repeatable, value parsed as YAML: `--set bots.count=20`,
`--set adversaries.0.speed=2`), on `run`, `validate`, `sweep` and `track`. Problems are
reported as `file:line:col: key.path: what was expected (got what)`, all at once; unknown
keys are refused (with a "did you mean"), duplicate keys too. Values are checked
strictly: `count: "5"` or `duration: true` are refused, integers are accepted where a
number is expected.

Units: metres, simulated seconds, charge as a fraction of a full battery (0..1), rates per
simulated second. `key[]` denotes each item of a list.
"""


def _type_name(annotation: Any) -> str:
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_type_name(a) for a in args)
    if origin is typing.Literal:
        return " \\| ".join(f"`{a}`" for a in args)
    if origin is list:
        return f"list of {_type_name(args[0])}"
    if origin is dict:
        return "mapping"
    if annotation is type(None):
        return "null"
    if inspect.isclass(annotation) and issubclass(annotation, BaseModel):
        return "section"
    return {int: "integer", float: "number", str: "string", bool: "boolean"}.get(
        annotation, getattr(annotation, "__name__", str(annotation)))


def _range(info: FieldInfo) -> str:
    parts = []
    for m in info.metadata:
        for name, sym in (("gt", ">"), ("ge", "≥"), ("lt", "<"), ("le", "≤")):
            v = getattr(m, name, None)
            if v is not None:
                parts.append(f"{sym} {v:g}" if isinstance(v, float) else f"{sym} {v}")
        if getattr(m, "min_length", None) is not None:
            parts.append(f"at least {m.min_length} items")
    return ", ".join(parts)


def _default(info: FieldInfo) -> str:
    if info.default_factory is not None:
        # The schema's factories take no argument (none reads the validated data).
        value = cast(Callable[[], Any], info.default_factory)()
    elif info.default is PydanticUndefined:
        return "**required**"
    else:
        value = info.default
    if isinstance(value, BaseModel):
        return "(section)"
    if isinstance(value, list) and value and isinstance(value[0], BaseModel):
        return f"{len(value)} item{'s' if len(value) != 1 else ''} (see below)"
    if isinstance(value, float):
        return f"`{value:.6g}`"
    return f"`{json.dumps(value)}`"


def _sub_model(annotation: Any) -> tuple[type[BaseModel], bool] | None:
    """(model, is a list) when the field holds a section or a list of sections."""
    for a in [annotation, *typing.get_args(annotation)]:
        if inspect.isclass(a) and issubclass(a, BaseModel):
            return a, False
        if typing.get_origin(a) is list:
            inner = typing.get_args(a)[0]
            if inspect.isclass(inner) and issubclass(inner, BaseModel):
                return inner, True
    return None


def _section(model: type[BaseModel], path: str, out: list[str]) -> None:
    title = f"`{path}`" if path else "Top level"
    doc = inspect.cleandoc(model.__doc__ or "").split("\n\n")[0].replace("\n", " ")
    out += [f"## {title}", "", doc, "", "| key | type | default | range | meaning |",
            "|---|---|---|---|---|"]
    subs = []
    for name, info in model.model_fields.items():
        desc = (info.description or "").replace("|", "\\|")
        out.append(f"| `{name}` | {_type_name(info.annotation)} | {_default(info)} | "
                   f"{_range(info)} | {desc} |")
        sub = _sub_model(info.annotation)
        if sub is not None:
            subs.append((f"{path}.{name}" if path else name, sub))
    out.append("")
    rules = [inspect.cleandoc(d.func.__doc__)
             for d in model.__pydantic_decorators__.model_validators.values() if d.func.__doc__]
    if rules:
        out += ["Checked together:", "", *[f"- {r}" for r in rules], ""]
    for sub_path, (sub_model, is_list) in subs:
        _section(sub_model, sub_path + ("[]" if is_list else ""), out)


def render_markdown() -> str:
    """The whole scenario reference as Markdown."""
    out = [_HEADER]
    _section(Scenario, "", out)
    return "\n".join(out).rstrip() + "\n"


def write(path: Path = DOCS_PATH) -> Path:
    """Write the reference to ``path`` (default ``docs/scenarios.md``)."""
    atomic_write_text(path, render_markdown())
    return path


if __name__ == "__main__":  # pragma: no cover
    print(write(Path(sys.argv[1]) if len(sys.argv) > 1 else DOCS_PATH))
