"""Velocity-Verlet integration on the device: the CPU's per-particle kick
(:func:`soilbin.engine.integrate._kick`, with the background drag's ``damping`` factor and the
type A rolling torque with or without its limiter) compiled for the device, in the CPU's two
passes (kick–drift, and the closing half kick). Frozen particles (``active`` False,
:mod:`soilbin.engine.freezing`) are skipped, as on the CPU."""

from __future__ import annotations

from numba import cuda, float64

from soilbin.engine.cuda.laws import device
from soilbin.engine.cuda.runtime import THREADS
from soilbin.engine.integrate import _kick, _kick_drift

d_kick = device(_kick)
d_kick_drift = device(_kick_drift)


@cuda.jit
def kick_drift(x, v, w, force, torque, mroll, mass, inertia, gx, gy, gz, dt, x_build, kicks,
               damping, active, limiter, part):  # fmt: skip
    """:func:`soilbin.engine.integrate.kick_drift` (without zeroing the accumulators: the pair
    pass sets them); each block's largest squared displacement since the last list build (m²,
    NaN sticks) goes to ``part[block]``."""
    sh = cuda.shared.array(THREADS, float64)
    half_dt = 0.5 * dt
    m = 0.0
    for i in range(cuda.grid(1), x.shape[0], cuda.gridsize(1)):
        d2 = d_kick_drift(i, x, v, w, force, torque, mroll, mass, inertia, gx, gy, gz, dt,
                          half_dt, x_build, kicks, damping, limiter, active[i])  # fmt: skip
        if d2 > m or d2 != d2:  # a NaN sticks, so the caller sees a broken state
            m = d2
    sh[cuda.threadIdx.x] = m
    cuda.syncthreads()
    if cuda.threadIdx.x == 0:
        for t in range(1, cuda.blockDim.x):
            d2 = sh[t]
            if d2 > m or d2 != d2:
                m = d2
        part[cuda.blockIdx.x] = m


@cuda.jit
def half_kick(v, w, force, torque, mroll, mass, inertia, gx, gy, gz, half_dt, damping, active,
              limiter):  # fmt: skip
    """:func:`soilbin.engine.integrate.half_kick`."""
    for i in range(cuda.grid(1), v.shape[0], cuda.gridsize(1)):
        if active[i]:
            d_kick(i, v, w, force, torque, mroll, mass, inertia, gx, gy, gz, half_dt, damping,
                   limiter)  # fmt: skip
