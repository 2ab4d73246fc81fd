"""``soilbin version``."""

import typer

from soilbin import __version__


def register(app: typer.Typer) -> None:
    """Add the ``version`` command to *app*."""

    @app.command()
    def version() -> None:
        """Print the soilbin version."""
        typer.echo(__version__)
