"""Field CSV files: a table preceded by ``#`` comment lines, some of them ``key = value``.

A field file looks like::

    # SYNTHETIC EXAMPLE: not measured data
    # angles_deg = 0, 20, 45
    time,cell_1,cell_2,cell_3
    0.00,10.2,11.0,9.8
    ...

Comment lines of the form ``# key = value`` become metadata (keys lower-cased, values kept as
stripped strings); other comment lines are free text.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from soilbin.errors import InputError


@dataclass(frozen=True)
class FieldFile:
    """A field file's table, header metadata and free-text header comments."""

    table: pd.DataFrame
    metadata: dict[str, str] = field(default_factory=dict)
    comments: tuple[str, ...] = ()


def read_field_csv(path: str | Path) -> FieldFile:
    """Read a field CSV file with ``#`` header comment lines.

    Parameters
    ----------
    path : str or Path
        The CSV file.

    Returns
    -------
    FieldFile
        Column names are stripped of surrounding whitespace.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "f.csv")
    >>> _ = open(p, "w").write("# note\\n# angles_deg = 0, 30\\na,b\\n1,2\\n")
    >>> f = read_field_csv(p)
    >>> f.metadata, f.comments, f.table.shape
    ({'angles_deg': '0, 30'}, ('note',), (1, 2))
    """
    path = Path(path)
    if not path.is_file():
        raise InputError("file", str(path), "an existing CSV file")
    metadata: dict[str, str] = {}
    comments: list[str] = []
    with path.open(encoding="utf-8") as handle:
        for line in handle:
            if not line.startswith("#"):
                break
            text = line[1:].strip()
            key, sep, value = text.partition("=")
            if sep and key.strip() and " " not in key.strip():
                metadata[key.strip().lower()] = value.strip()
            elif text:
                comments.append(text)
    try:
        table = pd.read_csv(path, comment="#", skipinitialspace=True)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise InputError("file", str(path), f"a readable CSV table ({exc})") from None
    table.columns = [str(c).strip() for c in table.columns]
    return FieldFile(table, metadata, tuple(comments))


def parse_number_list(text: str, field_name: str) -> tuple[float, ...]:
    """Parse ``"0, 20, 45"`` into floats, raising :class:`InputError` on bad text.

    Examples
    --------
    >>> parse_number_list("0, 20,45", "angles_deg")
    (0.0, 20.0, 45.0)
    """
    try:
        values = tuple(float(part) for part in text.split(",") if part.strip())
    except ValueError:
        raise InputError(field_name, text, "comma-separated numbers") from None
    if not values:
        raise InputError(field_name, text, "comma-separated numbers")
    return values
