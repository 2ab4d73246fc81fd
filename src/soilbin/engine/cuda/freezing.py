"""Far-field freezing on the device (:mod:`soilbin.engine.freezing`, same rules): the
particles' ``active`` flags live on the device beside their state; freezing and the wake checks
are kernels over the particles and the half list, with the watched geometries' boxes (a few
numbers, computed on the host as the CPU does) uploaded at each check.

With ``sleep_speed`` set, moving particles away from the watched geometries that stay at rest
freeze again (:func:`fall_asleep`, per particle, after the wake check, as on the CPU).

The wake check writes other particles' flags from many threads, as the CPU's does from many
rows; every write sets True, and a particle woken during the check is at rest (frozen
particles are held at rest), so it wakes nothing further in the same check: the result does not
depend on the order the threads run in.
"""

from __future__ import annotations

from numba import cuda

from soilbin.engine.cuda.laws import device
from soilbin.engine.freezing import _rest_check, _wake_pair

d_wake_pair = device(_wake_pair)
d_rest_check = device(_rest_check)


@cuda.jit(device=True, inline="always")
def _inside(x, radius, boxes, i):
    # soilbin.engine.freezing.inside_boxes for particle i: does it reach into any box?
    r = radius[i]
    for b in range(boxes.shape[0]):
        if (x[i, 0] + r >= boxes[b, 0] and x[i, 1] + r >= boxes[b, 1]
                and x[i, 2] + r >= boxes[b, 2] and x[i, 0] - r <= boxes[b, 3]
                and x[i, 1] - r <= boxes[b, 4] and x[i, 2] - r <= boxes[b, 5]):  # fmt: skip
            return True
    return False


@cuda.jit
def freeze_outside(x, radius, boxes, active, v, w):
    """Freeze the moving particles reaching into none of the boxes (lo, hi as 6 columns): held
    at rest from now on."""
    for i in range(cuda.grid(1), x.shape[0], cuda.gridsize(1)):
        if active[i] and not _inside(x, radius, boxes, i):
            active[i] = False
            for c in range(3):
                v[i, c] = 0.0
                w[i, c] = 0.0


@cuda.jit
def wake_inside(x, radius, boxes, active, near):
    """Mark the particles reaching into any of the boxes (``near``) and wake them."""
    for i in range(cuda.grid(1), x.shape[0], cuda.gridsize(1)):
        inside = _inside(x, radius, boxes, i)
        near[i] = inside
        if inside:
            active[i] = True


@cuda.jit
def wake_touched(x, v, radius, start, nbr, active, speed2):
    """:func:`soilbin.engine.freezing.wake_touched`, one half-list row per thread: wake the
    frozen particles touching a moving particle faster than √speed2 (m/s)."""
    for i in range(cuda.grid(1), x.shape[0], cuda.gridsize(1)):
        for e in range(start[i], start[i + 1]):
            d_wake_pair(x, v, radius, active, i, nbr[e], speed2)


@cuda.jit
def fall_asleep(v, w, radius, active, near, resting, speed2, checks):
    """:func:`soilbin.engine.freezing.fall_asleep`, one particle per thread: a moving particle
    away from the watched geometries slower than √speed2 (m/s, spin × radius included) for
    *checks* consecutive checks freezes, at rest."""
    for i in range(cuda.grid(1), v.shape[0], cuda.gridsize(1)):
        d_rest_check(i, v, w, radius, active, near, resting, speed2, checks)
