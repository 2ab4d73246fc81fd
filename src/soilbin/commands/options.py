"""The options several commands share, each declared once (its flag, type and help).

A command takes one as ``settings: Settings = ()`` and receives a tuple or list of strings;
``typer`` reads the flag and the help from the annotation.
"""

from __future__ import annotations

from typing import Annotated

import typer

AsJson = Annotated[bool, typer.Option("--json", help="Print one JSON object (SI units).")]
Settings = Annotated[
    list[str],
    typer.Option(
        "--set",
        help="KEY=VALUE override of the input file, validated with it, e.g. run.threads=1 or "
        "soil.static_friction=0.4 (repeatable).",
    ),
]
Quiet = Annotated[bool, typer.Option("--quiet", help="No progress output.")]
Threads = Annotated[int | None, typer.Option("--threads", help="Engine threads (default: all).")]
Overwrite = Annotated[bool, typer.Option("--overwrite", help="Replace an existing output.")]
