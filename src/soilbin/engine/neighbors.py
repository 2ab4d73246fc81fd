"""Cell grid and Verlet neighbour list with skin, with contact history carried across rebuilds.

At every rebuild the particles are reordered by cell (a counting sort, the slowest-varying
axis being the longest one), which keeps neighbours close in memory and bounds the index
distance D between any two listed neighbours. The list is a *half* list: row i holds the
neighbours j > i within R_i + R_j + skin. Rows are stored compressed (CSR:
``start[i]:start[i+1]``), so memory follows the real neighbour count: a row holds as many
neighbours as a particle has (the search rows widen when a particle has more than they hold),
unless a fixed ``capacity`` is set, whose overflow raises an error naming it. The history
(plastic overlap, tangential spring) sits beside each entry and is matched to the old list by
pair on every rebuild, flipping the spring's sign when the pair's orientation flips.
"""

from __future__ import annotations

import logging

import numpy as np
from numba import njit, prange

from soilbin.engine.state import take_rows
from soilbin.errors import CapacityError, InputError


def grid_layout(position, cell_size):
    """Origin, cell counts and axis order of a grid covering *position* (m) with *cell_size*.

    The axis order lists the grid axes from slowest- to fastest-varying in the linear cell
    key; the longest axis is slowest so that chunks of the sorted order are many.

    Examples
    --------
    >>> lo, dims, order = grid_layout(np.array([[0, 0, 0], [1.0, 0.2, 0.1]]), 0.1)
    >>> dims.tolist(), order.tolist()
    ([11, 3, 2], [0, 1, 2])
    """
    lo, hi = _bounds(position)
    lo -= 1e-9
    hi += 1e-9
    dims = np.maximum(np.floor((hi - lo) / cell_size).astype(np.int64) + 1, 1)
    order = np.argsort(-dims, kind="stable").astype(np.int64)
    return lo, dims, order


@njit(parallel=True, cache=True)
def _bounds(x):
    """Per-axis minimum and maximum of the rows of *x* (N, 3), N ≥ 1 (NumPy's axis-0
    reductions over an (N, 3) array are many times slower)."""
    n = x.shape[0]
    chunks = max(1, min(64, n // 4096))
    size = (n + chunks - 1) // chunks
    part = np.empty((chunks, 6))
    for c in prange(chunks):
        lo0, lo1, lo2 = x[c * size, 0], x[c * size, 1], x[c * size, 2]
        hi0, hi1, hi2 = lo0, lo1, lo2
        for i in range(c * size, min(n, (c + 1) * size)):
            lo0, lo1, lo2, hi0, hi1, hi2 = _grow_bounds(x, i, lo0, lo1, lo2, hi0, hi1, hi2)
        part[c, 0], part[c, 1], part[c, 2] = lo0, lo1, lo2
        part[c, 3], part[c, 4], part[c, 5] = hi0, hi1, hi2
    lo = np.empty(3)
    hi = np.empty(3)
    for k in range(3):
        lo[k] = part[:, k].min()
        hi[k] = part[:, 3 + k].max()
    return lo, hi


@njit(cache=True, inline="always")
def _cell_coord(coord, lo, inv_cell, dim):
    """Cell index along one axis of a coordinate *coord* (m), for a grid starting at *lo* (m)
    with *inv_cell* cells per metre and *dim* cells, clamped into the grid."""
    return min(max(int((coord - lo) * inv_cell), 0), dim - 1)


@njit(cache=True, inline="always")
def _stencil_range(column, i, c0, c1, c_lo, c_hi, d0, d1, d2, cell_start):
    """Index range ``(first, end)`` of the particles (cell-sorted) of column *column* (0–4) of
    particle *i*'s forward half stencil around its cell (*c0*, *c1*) and fastest-axis cells
    *c_lo* to *c_hi*: its own column from particle i + 1 on, the next column, and the three
    columns of the next slab; empty outside the grid (*d0* × *d1* × *d2* cells)."""
    if column == 0:
        a, b = c0, c1
    elif column == 1:
        a, b = c0, c1 + 1
    else:
        a, b = c0 + 1, c1 + column - 3
    if a >= d0 or b < 0 or b >= d1:
        return 0, 0
    row = (a * d1 + b) * d2
    first = i + 1 if column == 0 else cell_start[row + c_lo]
    return first, cell_start[row + c_hi + 1]


@njit(cache=True, inline="always")
def _in_reach(x, radius, j, xi0, xi1, xi2, reach):
    """Is particle *j* within *reach* + its radius (m) of the point (*xi0*, *xi1*, *xi2*)?"""
    dx = x[j, 0] - xi0
    dy = x[j, 1] - xi1
    dz = x[j, 2] - xi2
    cut = reach + radius[j]
    return dx * dx + dy * dy + dz * dz < cut * cut


@njit(cache=True, inline="always")
def _grow_bounds(x, i, lo0, lo1, lo2, hi0, hi1, hi2):
    """The box from (*lo0*, *lo1*, *lo2*) to (*hi0*, *hi1*, *hi2*) (m) grown to hold row *i* of
    *x*."""
    return (min(lo0, x[i, 0]), min(lo1, x[i, 1]), min(lo2, x[i, 2]),
            max(hi0, x[i, 0]), max(hi1, x[i, 1]), max(hi2, x[i, 2]))  # fmt: skip


@njit(parallel=True, cache=True)
def _cell_keys(x, lo, inv_cell, dims, order):
    n = x.shape[0]
    keys = np.empty(n, np.int64)
    d1 = dims[order[1]]
    d2 = dims[order[2]]
    for i in prange(n):
        c0 = _cell_coord(x[i, order[0]], lo[order[0]], inv_cell, dims[order[0]])
        c1 = _cell_coord(x[i, order[1]], lo[order[1]], inv_cell, d1)
        c2 = _cell_coord(x[i, order[2]], lo[order[2]], inv_cell, d2)
        keys[i] = (c0 * d1 + c1) * d2 + c2
    return keys


@njit(cache=True)
def _counting_sort(keys, ncells):
    n = keys.shape[0]
    start = np.zeros(ncells + 1, np.int64)
    for i in range(n):
        start[keys[i] + 1] += 1
    for c in range(ncells):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, np.int64)
    for i in range(n):
        k = keys[i]
        order[fill[k]] = i
        fill[k] += 1
    return order, start


def sort_by_cell(position, cell_size):
    """Permutation that orders particles by cell, and the grid of the sorted particles.

    Returns
    -------
    order : ndarray of int64
        New-to-old index: ``position[order]`` is cell-sorted.
    grid : tuple
        (lo, inv_cell, dims, axis_order, cell_start) for :func:`build_half_list`.

    Examples
    --------
    >>> x = np.array([[0.25, 0.0, 0.0], [0.05, 0.0, 0.0]])
    >>> sort_by_cell(x, 0.1)[0].tolist()
    [1, 0]
    """
    lo, dims, axis_order = grid_layout(position, cell_size)
    inv = 1.0 / cell_size
    keys = _cell_keys(position, lo, inv, dims, axis_order)
    order, start = _counting_sort(keys, int(np.prod(dims)))
    return order, (lo, inv, dims, axis_order, start)


@njit(parallel=True, cache=True)
def _search(x, radius, skin, lo, inv_cell, dims, axis_order, cell_start, slots, count):
    # The three cells along the fastest axis of one (a, b) column have consecutive keys, so
    # their particles form one contiguous index range: the forward half stencil is five ranges
    # (own column from our own cell on, the next column, and the three columns of the next
    # slab), which cells of smaller key do not enter since they hold only particles j < i.
    n = x.shape[0]
    cap = slots.shape[1]
    d0 = dims[axis_order[0]]
    d1 = dims[axis_order[1]]
    d2 = dims[axis_order[2]]
    for i in prange(n):
        c0 = _cell_coord(x[i, axis_order[0]], lo[axis_order[0]], inv_cell, d0)
        c1 = _cell_coord(x[i, axis_order[1]], lo[axis_order[1]], inv_cell, d1)
        c2 = _cell_coord(x[i, axis_order[2]], lo[axis_order[2]], inv_cell, d2)
        xi0, xi1, xi2 = x[i, 0], x[i, 1], x[i, 2]
        reach = radius[i] + skin
        c_lo = max(c2 - 1, 0)
        c_hi = min(c2 + 1, d2 - 1)
        cnt = 0
        for column in range(5):
            first, end = _stencil_range(column, i, c0, c1, c_lo, c_hi, d0, d1, d2, cell_start)
            for j in range(first, end):
                slots[i, min(cnt, cap - 1)] = j  # branch-free append; overflow is reported
                cnt += _in_reach(x, radius, j, xi0, xi1, xi2, reach)
        count[i] = cnt


@njit(parallel=True, cache=True)
def _compact(slots, count, start, nbr, owner):
    for i in prange(count.shape[0]):
        at = start[i]
        for k in range(count[i]):
            nbr[at + k] = slots[i, k]
            owner[at + k] = i


@njit(parallel=True, cache=True)
def _carry_history(start, nbr, source, old_start, old_nbr, old_d0, old_xi, d0, xi):
    n = start.shape[0] - 1
    for i in prange(n):
        oi = source[i]
        for e in range(start[i], start[i + 1]):
            _carry_entry(e, oi, source[nbr[e]], old_start, old_nbr, old_d0, old_xi, d0, xi)


@njit(cache=True, inline="always")
def _carry_entry(e, oi, oj, old_start, old_nbr, old_d0, old_xi, d0, xi):
    """The history of entry *e* of the new list, the pair of old particles *oi* and *oj* (−1:
    new): the old list's entry for the pair, the springs' sign flipped when the pair swapped
    rows; zero for a new pair."""
    w = xi.shape[1]
    d0[e] = 0.0
    for c in range(w):
        xi[e, c] = 0.0
    if oi < 0 or oj < 0:
        return
    for m in range(old_start[oi], old_start[oi + 1]):
        if old_nbr[m] == oj:
            d0[e] = old_d0[m]
            for c in range(min(w, old_xi.shape[1])):
                xi[e, c] = old_xi[m, c]
            return
    for m in range(old_start[oj], old_start[oj + 1]):  # swapped rows: ξ (and M, type C) flip
        if old_nbr[m] == oi:
            d0[e] = old_d0[m]
            for c in range(min(w, old_xi.shape[1])):
                xi[e, c] = -old_xi[m, c]
            return


@njit(parallel=True, cache=True)
def _max_index_distance(start, nbr):
    n = start.shape[0] - 1
    best = np.zeros(max(n, 1), np.int64)
    for i in prange(n):
        m = 0
        for e in range(start[i], start[i + 1]):
            d = nbr[e] - i
            if d > m:
                m = d
        best[i] = m
    return best.max()


SEARCH_WIDTH = 16  # search rows hold this many neighbours, widened (up to capacity) if needed
log = logging.getLogger("soilbin")


class NeighborList:
    """Half Verlet list (CSR rows) with per-pair contact history.

    Parameters
    ----------
    capacity : int, optional
        A fixed limit on the neighbours j > i within R_i + R_j + skin of one particle, whose
        overflow raises :class:`~soilbin.errors.CapacityError` naming
        ``run.neighbor_capacity``; None (the default) lets rows grow as long as memory allows.
        History is never dropped.
    skin : float
        Verlet skin, m. The list is rebuilt once some particle has moved more than skin / 2.
    history_width : int
        Spring history per entry: 3 (tangential spring ξ) or 6 (ξ and the type C rolling
        torque M).

    Attributes
    ----------
    start : ndarray of int64 (N + 1,)
        Row i is ``nbr[start[i]:start[i + 1]]``.
    nbr, delta0, spring : ndarray
        Neighbour index (int32), plastic overlap (m) and springs ((E, history_width): ξ in m,
        then M in N·m) of each entry.
    owner : ndarray of int32 (E,)
        Row of each entry (``i`` of the pair).

    Examples
    --------
    >>> nl = NeighborList(skin=0.001)
    >>> x = np.array([[0.0, 0, 0], [0.0079, 0, 0], [0.1, 0, 0]])
    >>> order = nl.rebuild(x, np.full(3, 0.004), np.arange(3))
    >>> nl.row_lengths().tolist()
    [1, 0, 0]
    """

    def __init__(self, capacity: int | None = None, skin: float = 0.0008, history_width: int = 3):
        if capacity is not None and int(capacity) < 1:
            raise InputError("run.neighbor_capacity", capacity, "an integer >= 1 (or unset)")
        self.capacity = None if capacity is None else int(capacity)
        self.skin = float(skin)
        self.history_width = int(history_width)
        self.start = np.zeros(1, np.int64)
        self.nbr = np.zeros(0, np.int32)
        self.delta0 = np.zeros(0)
        self.spring = np.zeros((0, self.history_width))
        self.max_index_distance = 0
        self.builds = 0
        self._slots = np.zeros((0, min(self.capacity or SEARCH_WIDTH, SEARCH_WIDTH)), np.int32)
        # two sets of list buffers, reused build after build: large fresh allocations are
        # fresh pages, and first-touching them costs more than the build itself at 1 M
        self._current = (self.nbr, self.delta0, self.spring)
        self._spare = self._current
        self.owner = np.zeros(0, np.int32)  # row of each entry (for loops over entries)
        self._owner = self.owner

    def row_lengths(self) -> np.ndarray:
        """Number of listed neighbours of each particle."""
        return np.diff(self.start)

    def rebuild(self, position, radius, source):
        """Sort by cell and rebuild the list; return the new-to-old permutation.

        Parameters
        ----------
        position : ndarray (N, 3)
            Current positions, m, in the order the caller holds them.
        radius : ndarray (N,)
            Radii, m.
        source : ndarray of int64 (N,)
            For each current row, its row in the list's previous build (−1 for a new particle).

        Returns
        -------
        order : ndarray of int64
            The caller must reorder every per-particle array with ``a[order]``.
        """
        cell = 2.0 * float(radius.max()) + self.skin
        order, (lo, inv, dims, axis_order, cell_start) = sort_by_cell(position, cell)
        x = take_rows(position, order)
        r = take_rows(radius, order)
        n = len(r)
        if self._slots.shape[0] < n:
            self._slots = np.empty((int(n * 1.1) + 16, self._slots.shape[1]), np.int32)
        count = np.empty(n, np.int64)
        _search(x, r, self.skin, lo, inv, dims, axis_order, cell_start, self._slots, count)
        most = int(count.max()) if n else 0
        check_capacity(self.capacity, most, self.skin)
        if most >= self._slots.shape[1]:  # rare: widen the search rows and search again
            # (one spare column: the branch-free append writes each candidate at index count;
            # a quarter more, so that a bed compacting ahead of a tool is not searched again at
            # every new neighbour)
            width = most + 1 + most // 4
            log.info("neighbour search rows widened to %d (a particle has %d neighbours j > i "
                     "within R_i + R_j + skin)", width, most)  # fmt: skip
            self._slots = np.empty((self._slots.shape[0], width), np.int32)
            _search(x, r, self.skin, lo, inv, dims, axis_order, cell_start, self._slots, count)
        start = np.zeros(n + 1, np.int64)
        np.cumsum(count, out=start[1:])
        nbr, d0, xi = self._next_buffers(int(start[-1]))
        if len(self._owner) < len(nbr):
            self._owner = np.empty(len(self._current[0]), np.int32)
        self.owner = self._owner[: len(nbr)]
        _compact(self._slots, count, start, nbr, self.owner)
        _carry_history(start, nbr, np.ascontiguousarray(source[order]), self.start, self.nbr,
                       self.delta0, self.spring, d0, xi)  # fmt: skip
        self.start, self.nbr, self.delta0, self.spring = start, nbr, d0, xi
        self.max_index_distance = int(_max_index_distance(start, nbr))
        self.builds += 1
        return order

    def _next_buffers(self, entries: int):
        """Views of *entries* rows of the spare buffers (grown when short) for the list being
        built; the current list's buffers, still read by the build, become the spare set."""
        nbr, d0, xi = self._spare
        if len(nbr) < entries:
            size = int(entries * 1.1) + 64
            nbr, d0, xi = (np.empty(size, np.int32), np.empty(size),
                           np.empty((size, self.history_width)))  # fmt: skip
        self._spare = self._current
        self._current = (nbr, d0, xi)
        return nbr[:entries], d0[:entries], xi[:entries]

    def arrays(self) -> dict[str, np.ndarray]:
        """List and history arrays by name (for checkpoints)."""
        return {
            "nbr_start": self.start,
            "nbr": self.nbr,
            "nbr_delta0": self.delta0,
            "nbr_spring": self.spring,
        }

    def load_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        """Restore what :meth:`arrays` returned."""
        self.start = np.ascontiguousarray(arrays["nbr_start"])
        self.nbr = np.ascontiguousarray(arrays["nbr"])
        self.delta0 = np.ascontiguousarray(arrays["nbr_delta0"])
        self.spring = widen_springs(arrays["nbr_spring"], self.history_width)
        self._current = (self.nbr, self.delta0, self.spring)
        self._owner = self.owner = np.repeat(
            np.arange(len(self.start) - 1, dtype=np.int32), np.diff(self.start)
        )
        self.max_index_distance = int(_max_index_distance(self.start, self.nbr))


def check_capacity(capacity: int | None, most: int, skin: float) -> None:
    """Refuse a list whose longest row, *most* neighbours, exceeds a fixed *capacity* (None: no
    limit); *skin* (m) is named in the advice.

    Raises
    ------
    soilbin.errors.CapacityError
        Naming ``run.neighbor_capacity``.

    Examples
    --------
    >>> check_capacity(None, 40, 0.0008); check_capacity(40, 40, 0.0008)
    """
    if capacity is not None and most > capacity:
        raise CapacityError(
            f"neighbour capacity {capacity} per particle exceeded: a particle has "
            f"{most} neighbours within R_i + R_j + skin; raise run.neighbor_capacity or "
            f"leave it unset (rows then grow), or reduce run.skin ({skin} m)",
            "run.neighbor_capacity", most,
        )  # fmt: skip


def widen_springs(spring, width: int) -> np.ndarray:
    """*spring* history with *width* columns (a restart that adds type C rolling starts its
    rolling torques at zero).

    Examples
    --------
    >>> widen_springs(np.ones((1, 3)), 6).tolist()
    [[1.0, 1.0, 1.0, 0.0, 0.0, 0.0]]
    """
    spring = np.asarray(spring, float)
    out = np.zeros((*spring.shape[:-1], width))
    keep = min(width, spring.shape[-1])
    out[..., :keep] = spring[..., :keep]
    return out
