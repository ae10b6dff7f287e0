"""``ecosim report``: the §14 figures and a Markdown verdict from a sweep's runs."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

__all__ = ["register", "report"]


def report(
    directory: Annotated[Path, typer.Argument(help="A sweep folder (or any folder of runs).")],
    out: Annotated[Path | None, typer.Option(
        help="Where to write (default: DIRECTORY/report).")] = None,
    fraction: Annotated[float, typer.Option(
        min=0.01, max=1.0,
        help="Share of the episodes, at the end, over which methods are compared.")] = 0.5,
) -> None:
    """Draw Fig. 13-22 (PNG) and write report.md: who is ahead, by how much, with a test."""
    from analysis.report import build_report

    result = build_report(directory, out, fraction=fraction)  # AnalysisError is an EcosimError
    for f in result.figures:
        print(f)
    print(result.markdown)


def register(app: typer.Typer) -> None:
    """Add the ``report`` command to the CLI."""
    app.command("report", short_help="Draw the §14 figures (PNG) and write report.md.")(report)
