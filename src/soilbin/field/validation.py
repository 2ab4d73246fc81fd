"""DEM-versus-field validation tables, like the paper's Table 4.

The relative error is taken against the field measurement:
``(field - DEM) / field * 100``. This is the paper's sign convention: Table 4 gives +16.6 % for
the furrow area (65279 measured, 54420 simulated) and -19.4 % for the ridge height (36 measured,
43 simulated), so a positive error means the DEM under-predicts.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from soilbin.errors import InputError

RELATIVE_ERROR_DEFINITION = "(measured - simulated) / measured * 100 (baseline: field measurement)"


def validation_table(
    field: Mapping[str, float],
    dem: Mapping[str, float],
    units: Mapping[str, str] | None = None,
) -> pd.DataFrame:
    """Measured, simulated and relative error (%) of each parameter found in both inputs.

    Parameters
    ----------
    field : mapping of str to float
        Field-measured value of each parameter (any unit, the same as in *dem*).
    dem : mapping of str to float
        DEM-simulated value of the same parameters; its keys must equal *field*'s.
    units : mapping of str to str, optional
        Unit label of each parameter, added as a ``unit`` column.

    Returns
    -------
    pandas.DataFrame
        Columns ``parameter``, (``unit``), ``measured``, ``simulated``,
        ``relative_error_percent`` in *field*'s order; ``attrs["relative_error"]`` states the
        definition.

    Examples
    --------
    >>> t = validation_table({"draft_force": 927.0}, {"draft_force": 834.0})
    >>> t.round(1).values.tolist()
    [['draft_force', 927.0, 834.0, 10.0]]
    """
    if set(field) != set(dem):
        raise InputError(
            "parameters", sorted(set(field) ^ set(dem)), "present in both field and DEM results"
        )
    rows = []
    for name, measured in field.items():
        measured, simulated = float(measured), float(dem[name])
        if measured == 0 or not np.isfinite(measured) or not np.isfinite(simulated):
            raise InputError(f"field[{name}]", measured, "finite and non-zero (the baseline)")
        row = {"parameter": name}
        if units is not None:
            row["unit"] = units.get(name, "")
        row.update(
            measured=measured,
            simulated=simulated,
            relative_error_percent=(measured - simulated) / measured * 100.0,
        )
        rows.append(row)
    table = pd.DataFrame(rows)
    table.attrs["relative_error"] = RELATIVE_ERROR_DEFINITION
    return table
