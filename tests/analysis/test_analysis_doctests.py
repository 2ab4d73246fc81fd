import doctest
import importlib

import pytest

MODULES = [
    "soilbin.analysis.frames",
    "soilbin.analysis.draft",
    "soilbin.analysis.lattice",
    "soilbin.analysis.surface",
    "soilbin.analysis.disturbance",
    "soilbin.analysis.density",
    "soilbin.analysis.performance",
    "soilbin.analysis.metrics",
    "soilbin.analysis.figures",
    "soilbin.analytic.wedge",
    "soilbin.analytic.godwin_odogherty",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.failed == 0 and result.attempted > 0
