"""Field data: load-cell draft, pin-profiler furrow scans, operating speed, DEM validation.

Modules
-------
files
    Reading field CSV files with ``# key = value`` header lines.
loadcells
    Load-cell channels and mounting angles → net horizontal draft, steady state, replicates.
profiler
    Pin-profiler surface and failure-boundary scans → furrow metrics per location.
speed
    Operating speed from a timed travel distance.
validation
    DEM-versus-field validation tables (the paper's Table 4).
"""
