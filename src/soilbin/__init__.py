"""soilbin: a virtual soil bin for designing and evaluating soil-engaging tools with DEM.

All quantities are SI (m, s, kg, N, Pa, J/m³) unless a name says otherwise.
"""

__version__ = "0.1.0"
