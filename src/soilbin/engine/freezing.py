"""Far-field freezing: particles far from where the work is are held still and skipped.

A tool disturbs the soil around it; a bed of a million particles mostly rests until the tool
comes. Frozen particles are held where they are, at rest: they are not integrated, the
contacts between two of them are not computed (their contact history is kept as it is, so a
woken particle carries on with its plastic overlaps and springs), and their contacts with
moving particles are computed as usual, so a moving particle feels the frozen bed as a bed.
A frozen particle wakes — and stays awake — when

- it comes within ``wake_distance`` of the bounding box of a watched geometry (the tool), or
- it touches a moving particle faster than ``wake_speed`` (disturbance spreading through the
  soil).

With ``sleep_speed`` set, a moving particle away from the watched geometries that has stayed
slower than it (spin times radius included) for ``sleep_time`` freezes again: the soil the
tool has passed, come to rest. Keep ``sleep_speed`` well below any speed a measurement
distinguishes (the disturbance threshold), since a frozen particle reads as at rest.

The checks run every ``check_interval`` steps. Chrono DEM-Engine users get the same saving
from fixed families. Measured on the demo (benchmarks/RESULTS.md, "Far-field freezing
against none"), freezing moves the draft, the furrow area and the ridge height by more than
the seed-to-seed scatter, so passes run without it unless ``run.freeze`` asks for it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from soilbin.errors import InputError


@dataclass(frozen=True)
class Freezing:
    """When frozen particles wake.

    Parameters
    ----------
    watch : tuple of str
        Names of the geometries whose surroundings are kept moving (the tool).
    wake_distance : float
        m around the watched geometries' bounding boxes within which particles move.
    wake_speed : float
        m/s: a frozen particle touching a moving one faster than this wakes.
    check_interval : int
        Steps between the checks.
    sleep_speed : float, optional
        m/s: a particle slower than this for ``sleep_time`` freezes again (None: never).
    sleep_time : float
        s a particle must stay slower than ``sleep_speed`` to freeze again.

    Examples
    --------
    >>> Freezing(("tool",), wake_distance=0.1).wake_speed
    0.005
    """

    watch: tuple = ("tool",)
    wake_distance: float = 0.15
    wake_speed: float = 0.005
    check_interval: int = 10
    sleep_speed: float | None = None
    sleep_time: float = 0.05

    def __post_init__(self):
        if not self.wake_distance >= 0:
            raise InputError("run.freeze_wake_distance", self.wake_distance, ">= 0 m")
        if not self.wake_speed > 0:
            raise InputError("run.freeze_wake_speed", self.wake_speed, "> 0 m/s")
        if int(self.check_interval) < 1:
            raise InputError("freezing.check_interval", self.check_interval, ">= 1 step")
        if self.sleep_speed is not None and not 0 < self.sleep_speed < self.wake_speed:
            raise InputError("run.freeze_sleep_speed", self.sleep_speed,
                             f"> 0 and below the wake speed ({self.wake_speed} m/s)")  # fmt: skip


def inside_boxes(position, radius, boxes) -> np.ndarray:
    """Mask of particles reaching into any of the boxes ``(lo, hi)`` (m).

    Examples
    --------
    >>> x = np.array([[0.0, 0, 0], [1.0, 0, 0]])
    >>> inside_boxes(x, np.full(2, 0.1), [(np.full(3, -0.05), np.full(3, 0.05))]).tolist()
    [True, False]
    """
    hit = np.zeros(len(radius), bool)
    for lo, hi in boxes:
        r = radius[:, None]
        hit |= np.all((position + r >= lo) & (position - r <= hi), axis=1)
    return hit


@njit(cache=True, inline="always")
def _wake_pair(x, v, radius, active, i, j, speed2):
    """Wake particles *i* and *j* when one is frozen, they touch, and the moving one is faster
    than √speed2 (m/s); returns whether they woke."""
    if active[i] == active[j]:
        return False
    dx = x[j, 0] - x[i, 0]
    dy = x[j, 1] - x[i, 1]
    dz = x[j, 2] - x[i, 2]
    reach = radius[i] + radius[j]
    if dx * dx + dy * dy + dz * dz >= reach * reach:
        return False
    mover = i if active[i] else j
    s2 = v[mover, 0] ** 2 + v[mover, 1] ** 2 + v[mover, 2] ** 2
    if s2 > speed2:
        active[i] = True
        active[j] = True
        return True
    return False


@njit(parallel=True, cache=True)
def wake_touched(x, v, radius, start, nbr, active, speed2):
    """Wake the frozen particles touching a moving particle faster than √speed2 (m/s); return
    how many woke. (Rows write to other particles' flags: every write sets 1, so a race only
    repeats it.)

    Examples
    --------
    >>> x = np.array([[0.0, 0, 0], [0.0079, 0, 0]]); v = np.array([[0.1, 0, 0], [0.0, 0, 0]])
    >>> active = np.array([True, False])
    >>> wake_touched(x, v, np.full(2, 0.004), np.array([0, 1, 1]), np.array([1], np.int32),
    ...              active, 1e-6), active.tolist()
    (1, [True, True])
    """
    n = x.shape[0]
    woke = np.zeros(n, np.int64)
    for i in prange(n):
        for e in range(start[i], start[i + 1]):
            woke[i] += _wake_pair(x, v, radius, active, np.int64(i), np.int64(nbr[e]), speed2)
    return woke.sum()


@njit(parallel=True, cache=True)
def fall_asleep(v, w, radius, active, near, resting, speed2, checks):
    """Count, per moving particle away from the watched geometries (``near`` False), the
    consecutive checks it was slower than √speed2 (m/s, spin × radius included); freeze it (at
    rest) after *checks* of them.

    Examples
    --------
    >>> v = np.array([[1e-5, 0, 0], [0.1, 0, 0]]); w = np.zeros((2, 3))
    >>> active = np.ones(2, np.bool_); resting = np.zeros(2, np.int32)
    >>> for _ in range(3):
    ...     fall_asleep(v, w, np.full(2, 0.004), active, np.zeros(2, np.bool_), resting, 1e-6, 3)
    >>> active.tolist(), resting.tolist()
    ([False, True], [0, 0])
    """
    for i in prange(v.shape[0]):
        _rest_check(i, v, w, radius, active, near, resting, speed2, checks)


@njit(cache=True, inline="always")
def _rest_check(i, v, w, radius, active, near, resting, speed2, checks):
    """Particle *i*'s part of :func:`fall_asleep`: count its check at rest, or start again, and
    freeze it at rest after *checks* of them."""
    if not active[i]:
        return
    r = radius[i]
    s2 = v[i, 0] ** 2 + v[i, 1] ** 2 + v[i, 2] ** 2
    s2 += (w[i, 0] ** 2 + w[i, 1] ** 2 + w[i, 2] ** 2) * r * r
    if near[i] or s2 >= speed2:
        resting[i] = 0
        return
    resting[i] += 1
    if resting[i] >= checks:
        resting[i] = 0
        active[i] = False
        for k in range(3):
            v[i, k] = 0.0
            w[i, k] = 0.0
