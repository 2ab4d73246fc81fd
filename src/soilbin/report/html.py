"""A small self-contained HTML report: headings, paragraphs, tables and embedded figures.

Figures are embedded as base64 PNG data URIs and the style sheet is inline, so the written file
opens anywhere without a network connection or any file beside it.

Examples
--------
>>> import tempfile, os
>>> import pandas as pd
>>> report = HtmlReport("Demo")
>>> report.add_paragraph("Draft force of two tools.")
>>> report.add_table(pd.DataFrame({"tool": ["a"], "draft_N": [834.0]}), "Table 1. Draft.")
>>> path = report.write(os.path.join(tempfile.mkdtemp(), "report.html"))
>>> "<table" in open(path).read()
True
"""

from __future__ import annotations

import base64
import html
import io
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

import pandas as pd
from matplotlib.figure import Figure

from soilbin.errors import InputError

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

_STYLE = """
body { font-family: sans-serif; max-width: 1100px; margin: 2em auto; padding: 0 1em;
       color: #222; line-height: 1.45; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 0.92em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: right; }
th { background: #eee; }
caption { caption-side: top; text-align: left; font-weight: bold; padding-bottom: 0.3em; }
figure { margin: 0.5em 0 1.5em; }
figure img { max-width: 100%; height: auto; }
figcaption { font-size: 0.92em; }
.row { display: flex; flex-wrap: wrap; gap: 1em; }
.row figure { flex: 1 1 0; min-width: 250px; }
"""


def _png_bytes(figure: Figure | str | Path, dpi: int) -> bytes:
    if isinstance(figure, Figure):
        buffer = io.BytesIO()
        figure.savefig(buffer, format="png", dpi=dpi, bbox_inches="tight")
        return buffer.getvalue()
    path = Path(figure)
    if not path.is_file():
        raise InputError("figure", str(figure), "a matplotlib Figure or an existing PNG file")
    data = path.read_bytes()
    if not data.startswith(PNG_SIGNATURE):
        raise InputError("figure", str(figure), "a PNG file")
    return data


class HtmlReport:
    """Build a self-contained HTML report piece by piece, then :meth:`write` it.

    Parameters
    ----------
    title : str
        Page title, also the first heading.
    dpi : int
        Resolution at which matplotlib figures are rendered.
    """

    def __init__(self, title: str, dpi: int = 120):
        self.title = title
        self.dpi = dpi
        self._parts: list[str] = []

    def add_heading(self, text: str, level: int = 2) -> None:
        """Add a heading of *level* 2–6 (level 1 is the title)."""
        if level not in range(2, 7):
            raise InputError("level", level, "an integer from 2 to 6")
        self._parts.append(f"<h{level}>{html.escape(text)}</h{level}>")

    def add_paragraph(self, text: str) -> None:
        """Add a paragraph of plain text (escaped)."""
        self._parts.append(f"<p>{html.escape(text)}</p>")

    def add_table(self, table: pd.DataFrame, caption: str = "", float_format: str = "{:.4g}"):
        """Add a pandas DataFrame as a table with a caption above it.

        Parameters
        ----------
        table : pandas.DataFrame
            The table; its index is written only when it is named.
        caption : str
            Caption text.
        float_format : str
            Format applied to float cells.
        """
        if not isinstance(table, pd.DataFrame):
            raise InputError("table", type(table).__name__, "a pandas DataFrame")
        body = table.to_html(
            index=table.index.name is not None,
            escape=True,
            border=0,
            float_format=float_format.format,
            na_rep="–",
        )
        if caption:
            body = body.replace(">", f"><caption>{html.escape(caption)}</caption>", 1)
        self._parts.append(body)

    def _figure_html(self, figure: Figure | str | Path, caption: str) -> str:
        encoded = base64.b64encode(_png_bytes(figure, self.dpi)).decode("ascii")
        alt = html.escape(caption or "figure", quote=True)
        text = f"<figcaption>{html.escape(caption)}</figcaption>" if caption else ""
        return f'<figure><img alt="{alt}" src="data:image/png;base64,{encoded}">{text}</figure>'

    def add_figure(self, figure: Figure | str | Path, caption: str = "") -> None:
        """Embed a matplotlib Figure or a PNG file (path) with a caption below it."""
        self._parts.append(self._figure_html(figure, caption))

    def add_side_by_side(
        self, figures: Sequence[Figure | str | Path], captions: Sequence[str] | None = None
    ) -> None:
        """Embed several figures in one row (they wrap on narrow screens)."""
        captions = list(captions) if captions is not None else [""] * len(figures)
        if len(captions) != len(figures) or not figures:
            raise InputError("captions", len(captions), f"one per figure ({len(figures)})")
        cells = "".join(self._figure_html(f, c) for f, c in zip(figures, captions, strict=True))
        self._parts.append(f'<div class="row">{cells}</div>')

    def to_html(self) -> str:
        """Return the whole document as a string."""
        title = html.escape(self.title)
        body = "\n".join(self._parts)
        return (
            '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            f"<title>{title}</title>\n<style>{_STYLE}</style>\n</head>\n<body>\n"
            f"<h1>{title}</h1>\n{body}\n</body>\n</html>\n"
        )

    def write(self, path: str | Path) -> Path:
        """Write the report to *path* atomically (temporary file in the same folder, rename).

        Returns
        -------
        Path
            The written file.
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
        try:
            with os.fdopen(handle, "w", encoding="utf-8") as stream:
                stream.write(self.to_html())
            os.chmod(temporary, 0o644)
            os.replace(temporary, path)
        except BaseException:
            Path(temporary).unlink(missing_ok=True)
            raise
        return path
