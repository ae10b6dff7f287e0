"""Build the API reference (HTML, from the docstrings) with pdoc; every warning is an error.

    python docs/build_api.py [OUT]        # default OUT: docs/api (not committed)

Documents the four import packages (``ecosim``, ``learning``, ``vision``, ``analysis``:
their public names) and the modules a researcher reads beside them (:data:`MODULES`).
Names that a package imports lazily (PEP 562 ``__getattr__``,
to keep the command line fast) are resolved first so that pdoc sees them.
"""

from __future__ import annotations

import importlib
import sys
import warnings
from pathlib import Path

PACKAGES = ("ecosim", "learning", "vision", "analysis")
#: Modules a researcher reads beside the packages' top-level names.
MODULES = ("ecosim.scenario", "ecosim.scenario.overrides", "ecosim.scenario.schema",
           "ecosim.sweep", "learning.roughsets", "learning.policies", "learning.records",
           "learning.usermethods", "learning.problems", "vision.config", "vision.tracker")


def build(out: Path) -> list[str]:
    """Write the reference into ``out``; return pdoc's warnings (empty when clean)."""
    import pdoc
    import pdoc.render

    for name in PACKAGES:  # lazily imported names become plain attributes
        mod = importlib.import_module(name)
        for attr in getattr(mod, "__all__", ()):
            setattr(mod, attr, getattr(mod, attr))
    pdoc.render.configure(docformat="google", footer_text="ecosim API reference")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        pdoc.pdoc(*PACKAGES, *MODULES, output_directory=out)
    return [f"{w.category.__name__}: {w.message}" for w in caught
            if "pdoc" in (w.filename or "")]


def main(argv: list[str]) -> int:
    """Build the API reference into ``argv[1]`` (default docs/api); 1 if pdoc warned."""
    out = Path(argv[1] if len(argv) > 1 else Path(__file__).parent / "api")
    problems = build(out)
    for p in problems:
        print(f"error: {p}", file=sys.stderr)
    if problems:
        print(f"error: {len(problems)} pdoc warning(s); fix the docstrings", file=sys.stderr)
        return 1
    print(f"API reference: {out}/index.html ({len(list(out.rglob('*.html')))} pages)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
