import os
import re

import pandas as pd
import pytest
from matplotlib.figure import Figure

from soilbin.errors import InputError
from soilbin.report.html import HtmlReport


def _figure(label="a"):
    fig = Figure(figsize=(2, 2))
    ax = fig.subplots()
    ax.plot([0, 1], [0, 1], label=label)
    return fig


def test_written_report_embeds_images_and_links_nothing_external(tmp_path):
    png = tmp_path / "saved.png"
    _figure().savefig(png)
    report = HtmlReport("Study <demo>")
    report.add_heading("Draft force")
    report.add_paragraph("Relative differences against the conventional shank & its mean.")
    report.add_table(pd.DataFrame({"tool": ["bio"], "draft_N": [834.0]}), "Table 1. Draft.")
    report.add_figure(_figure(), "Figure 1. A matplotlib figure.")
    report.add_figure(png, "Figure 2. A PNG file.")
    report.add_side_by_side([_figure("b"), png], ["(a) left", "(b) right"])
    path = report.write(tmp_path / "out" / "report.html")
    text = path.read_text(encoding="utf-8")
    assert text.startswith("<!DOCTYPE html>")
    assert len(re.findall(r'src="data:image/png;base64,[A-Za-z0-9+/=]+"', text)) == 4
    assert "http://" not in text and "https://" not in text
    assert "<link" not in text and "<script" not in text
    assert "<caption>Table 1. Draft.</caption>" in text
    assert "Study &lt;demo&gt;" in text and "shank &amp; its" in text
    assert "834" in text and 'class="row"' in text


def test_write_is_atomic_and_replaces(tmp_path, monkeypatch):
    target = tmp_path / "report.html"
    HtmlReport("first").write(target)
    HtmlReport("second").write(target)
    assert "second" in target.read_text()
    assert os.listdir(tmp_path) == ["report.html"]

    def fail(*args):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError):
        HtmlReport("third").write(target)
    assert "second" in target.read_text()
    assert os.listdir(tmp_path) == ["report.html"]


def test_bad_figures_tables_and_levels_are_rejected(tmp_path):
    report = HtmlReport("x")
    with pytest.raises(InputError, match="figure"):
        report.add_figure(tmp_path / "missing.png")
    not_png = tmp_path / "a.png"
    not_png.write_text("hello")
    with pytest.raises(InputError, match="PNG"):
        report.add_figure(not_png)
    with pytest.raises(InputError, match="table"):
        report.add_table([[1, 2]])
    with pytest.raises(InputError, match="level"):
        report.add_heading("h", level=1)
    with pytest.raises(InputError, match="captions"):
        report.add_side_by_side([_figure()], ["a", "b"])
