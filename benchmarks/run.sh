#!/usr/bin/env bash
# The engine benchmarks, one command: particle-steps per second and peak memory at 50 k, 200 k
# and 1 M particles (each in its own process, so peak memory is its own), then the side-by-side
# run against LAMMPS on the same packing and on the LAMMPS reference case (in.sc-granular). One JSON
# object per line.
#   bash benchmarks/run.sh            # all cores
#   THREADS=1 bash benchmarks/run.sh  # one thread
set -euo pipefail
cd "$(dirname "$0")/.."
py=${PYTHON:-.venv/bin/python}
threads=${THREADS:+--threads $THREADS}
for n in 50000 200000 1000000; do
  $py -m soilbin.cli bench engine --particles "$n" --steps "${STEPS:-400}" $threads --json
done
$py benchmarks/lammps_side_by_side.py --particles 200000 --steps "${STEPS:-300}" ${THREADS:+--threads $THREADS}
$py benchmarks/lammps_reference_case.py --cells 59 --steps "${STEPS:-300}" ${THREADS:+--threads $THREADS}
