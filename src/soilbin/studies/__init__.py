"""Studies: sweeps and replicates of scenarios, run in parallel, indexed in a results store.

- :mod:`soilbin.studies.spec` — study files and their expansion into runs and shared beds;
- :mod:`soilbin.studies.store` — the SQLite results store ``DIR/study.sqlite``;
- :mod:`soilbin.studies.runner` — resumable execution on Dask;
- :mod:`soilbin.studies.aggregate` — replicate statistics and baseline comparisons.
"""
