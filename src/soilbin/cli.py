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
from soilbin.errors import InputError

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
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        module.register(app)


_register_commands()


def main(argv: list[str] | None = None) -> None:
    """Run the command line; bad input prints one line and exits with status 2."""
    try:
        app(args=argv)
    except InputError as exc:
        typer.echo(f"error: {exc}", err=True)
        sys.exit(2)


if __name__ == "__main__":
    main()
