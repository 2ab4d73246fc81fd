"""The options several commands share, each declared once (its flag, type and help), and
:func:`parse_axis_settings`, the one reading of ``AXIS=VALUE`` items, and :func:`print_json`,
the one way a ``--json`` result is printed.

A command takes one as ``settings: Settings = ()`` and receives a tuple or list of strings;
``typer`` reads the flag and the help from the annotation.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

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
StudyFolder = Annotated[
    Path, typer.Argument(help="A study folder (soilbin study run --out DIR).", show_default=False)
]
Overwrite = Annotated[bool, typer.Option("--overwrite", help="Replace an existing output.")]


def parse_axis_settings(items: list[str], flag: str) -> dict[str, Any]:
    """Study settings from ``AXIS=VALUE`` items of the option *flag*: each value read as JSON
    where it is JSON (``35``, ``true``), else kept as text (``conventional``).

    Examples
    --------
    >>> parse_axis_settings(["tool.kind=conventional", "tool.rake_angle_deg=35"], "--baseline")
    {'tool.kind': 'conventional', 'tool.rake_angle_deg': 35}
    >>> parse_axis_settings(["tool.kind"], "--baseline")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    soilbin.errors.InputError: --baseline = 'tool.kind' is not allowed: must be AXIS=VALUE, ...
    """
    from soilbin.errors import InputError

    settings: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise InputError(flag, item, "AXIS=VALUE, e.g. tool.kind=conventional")
        try:
            settings[key.strip()] = json.loads(text)
        except ValueError:
            settings[key.strip()] = text
    return settings


def print_json(payload: Any) -> None:
    """Print *payload* as one line of strict JSON (:func:`soilbin.io.runfolder.plain_json`:
    NumPy values made plain, NaN as null), as every ``--json`` output is.

    Examples
    --------
    >>> import numpy as np
    >>> print_json({"draft_force": np.float64(812.5), "steady": float("nan")})
    {"draft_force": 812.5, "steady": null}
    """
    from soilbin.io.runfolder import plain_json

    typer.echo(json.dumps(plain_json(payload)))
