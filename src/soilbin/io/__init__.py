"""Files a run writes and reads; no physics here, only dicts and arrays of NumPy data.

Modules
-------
snapshots
    Particle snapshots in one HDF5 file (:class:`~soilbin.io.snapshots.SnapshotWriter`).
paraview
    ParaView time series of particles and tool meshes
    (:class:`~soilbin.io.paraview.ParaViewWriter`).
checkpoint
    Atomic checkpoint files for restart (:func:`~soilbin.io.checkpoint.save_checkpoint`).
runfolder
    A run folder that appears only when complete, ``metrics.json`` and ``forces.csv``; a
    virtual test run into one, and strict JSON of results.
lammps
    LAMMPS data files for side-by-side benchmarks.

All quantities are SI (m, s, kg, N, Pa); files state their units.
"""
