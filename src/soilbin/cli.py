"""The ``soilbin`` command: parses arguments, calls the library, prints.

Each module of :mod:`soilbin.commands` contributes its commands through a ``register(app)``
function, so every area of the package owns its own command-line surface.
"""

from __future__ import annotations

import importlib
import pkgutil
import sys

import typer

from soilbin import commands
from soilbin.errors import InputError, SoilbinError

app = typer.Typer(
    name="soilbin",
    help="A virtual soil bin: design and evaluate soil-engaging tools with DEM.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)


@app.callback()
def _root() -> None:
    """A virtual soil bin: design and evaluate soil-engaging tools with DEM."""


def _register_commands() -> None:
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name == "options":  # the shared option declarations, not a command
            continue
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        module.register(app)


_register_commands()


def _terminate(signum, frame):
    raise KeyboardInterrupt(f"signal {signum}")


def main(argv: list[str] | None = None) -> None:
    """Run the command line; bad input and engine limits print one line and exit with status
    2, and a terminating signal stops a run the way Ctrl-C does (its checkpoint kept)."""
    import logging
    import signal

    log = logging.getLogger("soilbin")
    if not log.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("soilbin: %(message)s"))
        log.addHandler(handler)
        log.setLevel(logging.INFO)
        log.propagate = False
    signal.signal(signal.SIGTERM, _terminate)
    try:
        app(args=argv)
    except (InputError, SoilbinError, FloatingPointError) as exc:
        typer.echo(f"error: {exc}", err=True)
        sys.exit(2)
    except KeyboardInterrupt:
        typer.echo("interrupted: an interrupted run keeps its folder; the same command "
                   "continues it", err=True)  # fmt: skip
        sys.exit(130)


if __name__ == "__main__":
    main()
