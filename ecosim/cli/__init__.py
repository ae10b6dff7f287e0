"""The ``ecosim`` command: the only place that sees every package.

Each subcommand lives in its own module in this folder and exposes ``register(app)``;
modules are discovered here, so adding a command never edits this file.  A user's
mistake (any :class:`learning.errors.EcosimError`) is printed as a plain message with exit
status 2, never as a traceback.
"""

from __future__ import annotations

import os
import signal
import threading


def _quiet_exit(signum: int, frame: object) -> None:
    """Ctrl-C while the commands are still being imported: nothing has started, leave quietly."""
    os._exit(130)


# Importing the commands (numpy, pandas, pyarrow, pydantic, typer) takes a second or more;
# a Ctrl-C in that time must not print an import traceback.  The handler is only in place
# while this module is being imported, then the previous one is restored.
_previous_sigint = None
if threading.current_thread() is threading.main_thread() and \
        signal.getsignal(signal.SIGINT) is signal.default_int_handler:
    _previous_sigint = signal.signal(signal.SIGINT, _quiet_exit)

import importlib  # noqa: E402
import pkgutil  # noqa: E402
import sys  # noqa: E402

import typer  # noqa: E402

from learning.errors import EcosimError  # noqa: E402

__all__ = ["app", "main"]



def rich_help() -> bool:
    """Rich help (panels in box drawing, colours) only on a terminal: piped, redirected or
    under ``TERM=dumb`` the help is plain text; ``NO_COLOR`` (https://no-color.org) turns
    the colours off on a terminal too (rich honours it)."""
    return sys.stdout.isatty() and os.environ.get("TERM") != "dumb"


app = typer.Typer(
    name="ecosim",
    help="Swarm-robotics reinforcement learning testbeds (Henry's thesis): run, track, sweep, "
         "report.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode="rich" if rich_help() else None,
)


def _load_commands() -> None:
    for mod in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if mod.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{mod.name}")
        register = getattr(module, "register", None)
        if register is not None:
            register(app)


try:
    _load_commands()
finally:
    if _previous_sigint is not None:
        signal.signal(signal.SIGINT, _previous_sigint)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    try:
        rv = app(args=argv, standalone_mode=False)
        if isinstance(rv, int):  # standalone_mode=False returns typer.Exit's code
            return rv
    except EcosimError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except typer.Exit as exc:
        return exc.exit_code
    except typer.Abort:
        print("aborted", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        return 130
    except Exception as exc:  # click's usage errors
        import click

        # typer >= 0.29 vendors click as typer._click, with its own exception classes
        vendored = getattr(getattr(typer, "_click", None), "ClickException", click.ClickException)
        if isinstance(exc, (click.ClickException, vendored)):
            exc.show()
            return exc.exit_code
        raise
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
