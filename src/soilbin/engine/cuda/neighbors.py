"""Sort-based cell list and Verlet list on the device, with contact history carried by pair.

At every rebuild:

1. the bounds and the largest radius are reduced per block (the host combines the partials and
   lays out the grid exactly as :func:`soilbin.engine.neighbors.grid_layout` does: origin,
   cell counts, the longest axis slowest);
2. each particle gets its linear cell key; a counting sort (counts by atomics, an exclusive
   prefix sum, a scatter, then an insertion sort of each cell's few particles by their old
   index) gives the permutation of the CPU's stable counting sort, particle for particle;
3. after the caller has gathered the particle arrays into that order, the *half* list is
   searched over the same five-column forward stencil as the CPU (count, prefix sum, fill), so
   row i lists the neighbours j > i within R_i + R_j + skin in the CPU's order; the history
   (plastic overlap δ0, springs ξ and, for type C rolling, M) sits beside each half-list entry in
   exactly the CPU's checkpoint layout (``nbr_start``, ``nbr``, ``nbr_delta0``, ``nbr_spring``);
4. the history is matched to the previous list by pair: entry (i, j) looks for its old pair in
   old row source[i], else in old row source[j] with the springs' sign flipped (the pair
   swapped rows), as :func:`soilbin.engine.neighbors._carry_history` does;
5. the half list is transposed (counts by atomics, prefix sum, scatter, then a sort of each
   row) into the *lower* list: for each particle j, the rows i < j whose half row holds j, in
   ascending i, each with the index of its half-list entry.

The force kernel (:mod:`soilbin.engine.cuda.pairs`) walks, for each particle, its lower list
then its half row: every pair is seen by both its particles, each gathering its own forces in
a fixed order (no atomics), and both evaluate the law for the pair in the same orientation
(from the lower index), from the same history entry, so the two results are bitwise equal and
opposite. Only the lower-index particle writes the updated history, into a second buffer (the
two buffers swap after every force pass), so no thread reads what another writes.
"""

from __future__ import annotations

import numpy as np
from numba import cuda, float64

from soilbin.engine.cuda.laws import device
from soilbin.engine.cuda.runtime import MAX_BLOCKS, THREADS, launch
from soilbin.engine.cuda.scan import block_max, exclusive_scan, fill
from soilbin.engine.neighbors import (
    _carry_entry,
    _cell_coord,
    _grow_bounds,
    _in_reach,
    _stencil_range,
    check_capacity,
    widen_springs,
)
from soilbin.errors import InputError

d_cell_coord = device(_cell_coord)
d_stencil_range = device(_stencil_range)
d_in_reach = device(_in_reach)
d_carry_entry = device(_carry_entry)
d_grow_bounds = device(_grow_bounds)


@cuda.jit
def _bounds(x, radius, part):
    # per-block min (0-2) and max (3-5) of the positions and max radius (6)
    sh = cuda.shared.array((7, THREADS), float64)
    tid = cuda.threadIdx.x
    i0 = min(cuda.grid(1), x.shape[0] - 1)
    lo0, lo1, lo2 = x[i0, 0], x[i0, 1], x[i0, 2]
    hi0, hi1, hi2 = lo0, lo1, lo2
    rmax = radius[i0]
    for i in range(cuda.grid(1), x.shape[0], cuda.gridsize(1)):
        lo0, lo1, lo2, hi0, hi1, hi2 = d_grow_bounds(x, i, lo0, lo1, lo2, hi0, hi1, hi2)
        rmax = max(rmax, radius[i])
    sh[0, tid] = lo0
    sh[1, tid] = lo1
    sh[2, tid] = lo2
    sh[3, tid] = hi0
    sh[4, tid] = hi1
    sh[5, tid] = hi2
    sh[6, tid] = rmax
    cuda.syncthreads()
    if tid == 0:
        b = cuda.blockIdx.x
        for k in range(7):
            m = sh[k, 0]
            for t in range(1, cuda.blockDim.x):
                m = min(m, sh[k, t]) if k < 3 else max(m, sh[k, t])
            part[b, k] = m


@cuda.jit
def _cell_keys(x, a0, a1, a2, lo0, lo1, lo2, inv_cell, d0, d1, d2, keys, counts):
    for i in range(cuda.grid(1), x.shape[0], cuda.gridsize(1)):
        c0 = d_cell_coord(x[i, a0], lo0, inv_cell, d0)
        c1 = d_cell_coord(x[i, a1], lo1, inv_cell, d1)
        c2 = d_cell_coord(x[i, a2], lo2, inv_cell, d2)
        key = (c0 * d1 + c1) * d2 + c2
        keys[i] = key
        cuda.atomic.add(counts, key, 1)


@cuda.jit
def _scatter(keys, start, filled, order):
    for i in range(cuda.grid(1), keys.shape[0], cuda.gridsize(1)):
        k = keys[i]
        order[start[k] + cuda.atomic.add(filled, k, 1)] = i


@cuda.jit
def _sort_segments(start, values, links):
    # insertion sort of each segment values[start[c]:start[c + 1]] (carrying links if given)
    carry = links.shape[0] > 0
    for c in range(cuda.grid(1), start.shape[0] - 1, cuda.gridsize(1)):
        for a in range(start[c] + 1, start[c + 1]):
            v = values[a]
            link = links[a] if carry else 0
            b = a - 1
            while b >= start[c] and values[b] > v:
                values[b + 1] = values[b]
                if carry:
                    links[b + 1] = links[b]
                b -= 1
            values[b + 1] = v
            if carry:
                links[b + 1] = link


@cuda.jit
def _search(x, radius, skin, a0, a1, a2, lo0, lo1, lo2, inv_cell, d0, d1, d2, cell_start,
            count, start, nbr, owner, part):  # fmt: skip
    # the CPU's forward half stencil (soilbin.engine.neighbors._search): own column from our
    # own cell on, the next column, the three columns of the next slab; with start of zero
    # length only counts (and the per-block largest count), else fills row i from start[i]
    sh = cuda.shared.array(THREADS, float64)
    filling = start.shape[0] > 0
    most = 0
    for i in range(cuda.grid(1), x.shape[0], cuda.gridsize(1)):
        c0 = d_cell_coord(x[i, a0], lo0, inv_cell, d0)
        c1 = d_cell_coord(x[i, a1], lo1, inv_cell, d1)
        c2 = d_cell_coord(x[i, a2], lo2, inv_cell, d2)
        xi0, xi1, xi2 = x[i, 0], x[i, 1], x[i, 2]
        reach = radius[i] + skin
        c_lo = max(c2 - 1, 0)
        c_hi = min(c2 + 1, d2 - 1)
        cnt = 0
        at = start[i] if filling else 0
        for column in range(5):
            first, end = d_stencil_range(column, i, c0, c1, c_lo, c_hi, d0, d1, d2, cell_start)
            for j in range(first, end):
                if d_in_reach(x, radius, j, xi0, xi1, xi2, reach):
                    if filling:
                        nbr[at + cnt] = j
                        owner[at + cnt] = i
                    cnt += 1
        if not filling:
            count[i] = cnt
        most = max(most, cnt)
    block_max(sh, most, part)


@cuda.jit
def _carry_history(start, nbr, owner, source, old_start, old_nbr, old_d0, old_xi, d0, xi):
    # soilbin.engine.neighbors._carry_history, one entry per thread
    for e in range(cuda.grid(1), nbr.shape[0], cuda.gridsize(1)):
        d_carry_entry(e, source[owner[e]], source[nbr[e]], old_start, old_nbr, old_d0, old_xi,
                      d0, xi)  # fmt: skip


@cuda.jit
def _lower_count(nbr, counts):
    for e in range(cuda.grid(1), nbr.shape[0], cuda.gridsize(1)):
        cuda.atomic.add(counts, nbr[e], 1)


@cuda.jit
def _lower_fill(nbr, owner, low_start, filled, low_nbr, low_link):
    for e in range(cuda.grid(1), nbr.shape[0], cuda.gridsize(1)):
        j = nbr[e]
        at = low_start[j] + cuda.atomic.add(filled, j, 1)
        low_nbr[at] = owner[e]
        low_link[at] = e


@cuda.jit
def _owners(start, owner):
    for i in range(cuda.grid(1), start.shape[0] - 1, cuda.gridsize(1)):
        for e in range(start[i], start[i + 1]):
            owner[e] = i


def _max_of_parts(part, blocks) -> float:
    return float(part[:blocks].copy_to_host().max())


class DeviceNeighborList:
    """The half Verlet list, its transpose and the pair history, on the device.

    Parameters
    ----------
    pool : soilbin.engine.cuda.runtime.Pool
        Where the list's device buffers live.
    capacity : int, optional
        A fixed limit on the neighbours j > i within R_i + R_j + skin of one particle, whose
        overflow raises :class:`~soilbin.errors.CapacityError` naming ``run.neighbor_capacity``,
        as on the CPU; None (the default) lets rows grow: the list is counted before it is
        filled, so a row holds as many neighbours as its particle has, with no device limit.
    skin : float
        Verlet skin, m.
    history_width : int
        3 (ξ) or 6 (ξ and the type C rolling torque M).

    Attributes
    ----------
    start, nbr, owner : device arrays
        Half list in CSR (int64 (N + 1,), int32 (E,), int32 (E,)).
    low_start, low_nbr, low_link : device arrays
        Lower list: the rows i < j that list j, and the half-list entry of each.
    delta0, spring : device arrays
        History of each half-list entry, m and m (N·m for M), (E,) and (E, history_width).
    """

    def __init__(self, pool, capacity: int | None = None, skin: float = 0.0008,
                 history_width: int = 3):  # fmt: skip
        if capacity is not None and int(capacity) < 1:
            raise InputError("run.neighbor_capacity", capacity, "an integer >= 1 (or unset)")
        self.pool = pool
        self.capacity = None if capacity is None else int(capacity)
        self.skin = float(skin)
        self.history_width = int(history_width)
        self.builds = 0
        self.generation = 0
        self.entries = 0
        self.n = 0
        self.start = pool.get("list0.start", 1, np.int64)
        launch(fill, 1, self.start, 0)
        self.nbr = pool.get("list0.nbr", 0, np.int32)
        self.owner = pool.get("list0.owner", 0, np.int32)
        self.delta0 = pool.get("hist0.d0", 0)
        self.spring = pool.get("hist0.xi", (0, self.history_width))
        self.delta0_next, self.spring_next = self.delta0, self.spring
        self.low_start = self.start
        self.low_nbr = self.nbr
        self.low_link = pool.get("low.link", 0, np.int32)
        self._hist = 0
        self.r_max = 0.0

    # ------------------------------------------------------------------ sorting
    def cell_order(self, x, radius, n: int):
        """Permutation (new-to-old, int64 device array) ordering the particles by cell, and the
        grid it used (host tuple)."""
        pool = self.pool
        blocks = launch(_bounds, n, x, radius, pool.get("bounds.part", (MAX_BLOCKS, 7)))
        part = pool.get("bounds.part", (MAX_BLOCKS, 7))[:blocks].copy_to_host()
        lo = part[:, :3].min(axis=0)
        hi = part[:, 3:6].max(axis=0)
        self.r_max = float(part[:, 6].max())
        cell = 2.0 * self.r_max + self.skin
        # soilbin.engine.neighbors.grid_layout, on the reduced bounds
        lo = lo - 1e-9
        hi = hi + 1e-9
        dims = np.maximum(np.floor((hi - lo) / cell).astype(np.int64) + 1, 1)
        axes = np.argsort(-dims, kind="stable").astype(np.int64)
        inv = 1.0 / cell
        ncells = int(np.prod(dims))
        a0, a1, a2 = (int(a) for a in axes)
        grid = (a0, a1, a2, float(lo[a0]), float(lo[a1]), float(lo[a2]), inv,
                int(dims[a0]), int(dims[a1]), int(dims[a2]))  # fmt: skip
        counts = pool.get("sort.counts", ncells, np.int64)
        launch(fill, ncells, counts, 0)
        keys = pool.get("sort.keys", n, np.int64)
        launch(_cell_keys, n, x, *grid, keys, counts)
        cell_start = exclusive_scan(pool, counts, ncells, "sort.start")
        launch(fill, ncells, counts, 0)
        order = pool.get("sort.order", n, np.int64)
        launch(_scatter, n, keys, cell_start, counts, order)
        launch(_sort_segments, ncells, cell_start, order, pool.get("sort.nolinks", 0, np.int32))
        return order, (grid, cell_start)

    # ------------------------------------------------------------------ building
    def build(self, x, radius, source, n: int, grid) -> None:
        """Search the half list of the cell-sorted particles *x*, *radius* (device arrays) and
        carry the history from the previous list (*source*: each row's row in the previous
        build, −1 for a new particle; int64 device array)."""
        pool = self.pool
        grid, cell_start = grid
        g = 1 - self.generation
        count = pool.get("search.count", n, np.int64)
        part = pool.get("search.part", MAX_BLOCKS)
        empty_i64 = pool.get("empty.i64", 0, np.int64)
        empty_i32 = pool.get("empty.i32", 0, np.int32)
        blocks = launch(_search, n, x, radius, self.skin, *grid, cell_start, count, empty_i64,
                        empty_i32, empty_i32, part)  # fmt: skip
        if self.capacity is not None:
            check_capacity(self.capacity, int(_max_of_parts(part, blocks)), self.skin)
        start = exclusive_scan(pool, count, n, f"list{g}.start")
        entries = int(start[n : n + 1].copy_to_host()[0])
        nbr = pool.get(f"list{g}.nbr", entries, np.int32)
        owner = pool.get(f"list{g}.owner", entries, np.int32)
        launch(_search, n, x, radius, self.skin, *grid, cell_start, count, start, nbr, owner,
               part)  # fmt: skip
        h = 1 - self._hist
        d0 = pool.get(f"hist{h}.d0", entries)
        xi = pool.get(f"hist{h}.xi", (entries, self.history_width))
        launch(_carry_history, entries, start, nbr, owner, source, self.start, self.nbr,
               self.delta0, self.spring, d0, xi)  # fmt: skip
        self._set(start, nbr, owner, d0, xi, n, entries, g, h)
        self.builds += 1

    def load(self, start, nbr, delta0, spring) -> None:
        """Take a half list and its history from host arrays (a checkpoint: the CPU's
        ``nbr_start``, ``nbr``, ``nbr_delta0``, ``nbr_spring``)."""
        pool = self.pool
        n = len(start) - 1
        entries = int(start[-1])
        g, h = 1 - self.generation, 1 - self._hist
        d_start = pool.get(f"list{g}.start", n + 1, np.int64)
        d_start.copy_to_device(np.ascontiguousarray(start, np.int64))
        d_nbr = pool.get(f"list{g}.nbr", entries, np.int32)
        owner = pool.get(f"list{g}.owner", entries, np.int32)
        d0 = pool.get(f"hist{h}.d0", entries)
        xi = pool.get(f"hist{h}.xi", (entries, self.history_width))
        if entries:
            d_nbr.copy_to_device(np.ascontiguousarray(nbr, np.int32))
            d0.copy_to_device(np.ascontiguousarray(delta0, np.float64))
            xi.copy_to_device(widen_springs(spring, self.history_width))
        launch(_owners, n, d_start, owner)
        self._set(d_start, d_nbr, owner, d0, xi, n, entries, g, h)

    def _set(self, start, nbr, owner, d0, xi, n, entries, g, h) -> None:
        pool = self.pool
        self.start, self.nbr, self.owner = start, nbr, owner
        self.delta0, self.spring = d0, xi
        self.delta0_next = pool.get(f"hist{1 - h}.d0", entries)
        self.spring_next = pool.get(f"hist{1 - h}.xi", (entries, self.history_width))
        self.generation, self._hist = g, h
        self.n, self.entries = n, entries
        # the lower list: transpose of the half list
        counts = pool.get("low.counts", max(n, 1), np.int64)[:n]
        launch(fill, n, counts, 0)
        launch(_lower_count, entries, nbr, counts)
        self.low_start = exclusive_scan(pool, counts, n, "low.start")
        launch(fill, n, counts, 0)
        self.low_nbr = pool.get("low.nbr", entries, np.int32)
        self.low_link = pool.get("low.link", entries, np.int32)
        launch(_lower_fill, entries, nbr, owner, self.low_start, counts, self.low_nbr,
               self.low_link)  # fmt: skip
        launch(_sort_segments, n, self.low_start, self.low_nbr, self.low_link)

    def swap_history(self) -> None:
        """After a force pass: the history it wrote becomes the current one."""
        self.delta0, self.delta0_next = self.delta0_next, self.delta0
        self.spring, self.spring_next = self.spring_next, self.spring
        self._hist = 1 - self._hist

    def arrays(self) -> dict[str, np.ndarray]:
        """The half list and its history as host arrays, in the CPU's checkpoint layout."""
        return {
            "nbr_start": self.start.copy_to_host(),
            "nbr": self.nbr.copy_to_host() if self.entries else np.zeros(0, np.int32),
            "nbr_delta0": self.delta0.copy_to_host() if self.entries else np.zeros(0),
            "nbr_spring": (self.spring.copy_to_host() if self.entries
                           else np.zeros((0, self.history_width))),
        }  # fmt: skip

    def row_lengths(self) -> np.ndarray:
        """Number of listed neighbours j > i of each particle (host array)."""
        return np.diff(self.start.copy_to_host())
