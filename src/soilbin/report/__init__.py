"""Figures and the HTML report.

Modules
-------
html
    :class:`~soilbin.report.html.HtmlReport`, a self-contained HTML report builder.
trend
    Trend figures of metrics against a swept variable with error bars, and the best setting.
"""
