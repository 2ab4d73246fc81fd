"""Cell grid and Verlet neighbour list with skin, with contact history carried across rebuilds.

At every rebuild the particles are reordered by cell (a counting sort, the slowest-varying
axis being the longest one), which keeps neighbours close in memory and bounds the index
distance D between any two listed neighbours. The list is a *half* list: row i holds the
neighbours j > i, within R_i + R_j + skin, in a fixed capacity per particle. Its history
(plastic overlap, tangential spring) sits in the same slots and is matched to the old list by
pair on every rebuild, flipping the spring's sign when the pair's orientation flips.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from soilbin.errors import CapacityError


def grid_layout(position, cell_size):
    """Origin, cell counts and axis order of a grid covering *position* (m) with *cell_size*.

    The axis order lists the grid axes from slowest- to fastest-varying in the linear cell
    key; the longest axis is slowest so that chunks of the sorted order are many.

    Examples
    --------
    >>> lo, dims, order = grid_layout(np.array([[0, 0, 0], [1.0, 0.2, 0.1]]), 0.1)
    >>> dims.tolist(), order.tolist()
    [[11, 3, 2], [0, 1, 2]]
    """
    lo = position.min(axis=0) - 1e-9
    hi = position.max(axis=0) + 1e-9
    dims = np.maximum(np.floor((hi - lo) / cell_size).astype(np.int64) + 1, 1)
    order = np.argsort(-dims, kind="stable").astype(np.int64)
    return lo, dims, order


@njit(cache=True)
def _cell_keys(x, lo, inv_cell, dims, order):
    n = x.shape[0]
    keys = np.empty(n, np.int64)
    d1 = dims[order[1]]
    d2 = dims[order[2]]
    for i in range(n):
        c0 = min(max(int((x[i, order[0]] - lo[order[0]]) * inv_cell), 0), dims[order[0]] - 1)
        c1 = min(max(int((x[i, order[1]] - lo[order[1]]) * inv_cell), 0), d1 - 1)
        c2 = min(max(int((x[i, order[2]] - lo[order[2]]) * inv_cell), 0), d2 - 1)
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
def _build_half_list(x, radius, skin, lo, inv_cell, dims, axis_order, cell_start, nbr, count):
    n = x.shape[0]
    cap = nbr.shape[1]
    d0 = dims[axis_order[0]]
    d1 = dims[axis_order[1]]
    d2 = dims[axis_order[2]]
    for i in prange(n):
        c0 = min(max(int((x[i, axis_order[0]] - lo[axis_order[0]]) * inv_cell), 0), d0 - 1)
        c1 = min(max(int((x[i, axis_order[1]] - lo[axis_order[1]]) * inv_cell), 0), d1 - 1)
        c2 = min(max(int((x[i, axis_order[2]] - lo[axis_order[2]]) * inv_cell), 0), d2 - 1)
        cnt = 0
        for a in range(max(c0 - 1, 0), min(c0 + 2, d0)):
            for b in range(max(c1 - 1, 0), min(c1 + 2, d1)):
                for c in range(max(c2 - 1, 0), min(c2 + 2, d2)):
                    key = (a * d1 + b) * d2 + c
                    for j in range(max(cell_start[key], i + 1), cell_start[key + 1]):
                        dx = x[j, 0] - x[i, 0]
                        dy = x[j, 1] - x[i, 1]
                        dz = x[j, 2] - x[i, 2]
                        cut = radius[i] + radius[j] + skin
                        if dx * dx + dy * dy + dz * dz < cut * cut:
                            if cnt < cap:
                                nbr[i, cnt] = j
                            cnt += 1
        count[i] = cnt


@njit(parallel=True, cache=True)
def _carry_history(nbr, count, source, old_nbr, old_count, old_d0, old_xi, d0, xi):
    n = nbr.shape[0]
    for i in prange(n):
        oi = source[i]
        for k in range(count[i]):
            oj = source[nbr[i, k]]
            d0[i, k] = 0.0
            xi[i, k, 0] = 0.0
            xi[i, k, 1] = 0.0
            xi[i, k, 2] = 0.0
            if oi < 0 or oj < 0:
                continue
            found = False
            for m in range(old_count[oi]):
                if old_nbr[oi, m] == oj:
                    d0[i, k] = old_d0[oi, m]
                    xi[i, k, 0] = old_xi[oi, m, 0]
                    xi[i, k, 1] = old_xi[oi, m, 1]
                    xi[i, k, 2] = old_xi[oi, m, 2]
                    found = True
                    break
            if not found:
                for m in range(old_count[oj]):
                    if old_nbr[oj, m] == oi:
                        d0[i, k] = old_d0[oj, m]
                        xi[i, k, 0] = -old_xi[oj, m, 0]
                        xi[i, k, 1] = -old_xi[oj, m, 1]
                        xi[i, k, 2] = -old_xi[oj, m, 2]
                        break


@njit(parallel=True, cache=True)
def _max_index_distance(nbr, count):
    n = nbr.shape[0]
    best = np.zeros(n, np.int64)
    for i in prange(n):
        m = 0
        for k in range(count[i]):
            d = nbr[i, k] - i
            if d > m:
                m = d
        best[i] = m
    return best.max() if n else 0


class NeighborList:
    """Half Verlet list with per-pair contact history in fixed slots.

    Parameters
    ----------
    capacity : int
        Neighbour slots per particle (j > i within R_i + R_j + skin). Overflow raises
        :class:`~soilbin.errors.CapacityError` naming this capacity; history is never dropped.
    skin : float
        Verlet skin, m. The list is rebuilt once some particle has moved more than skin / 2.

    Examples
    --------
    >>> nl = NeighborList(capacity=8, skin=0.001)
    >>> x = np.array([[0.0, 0, 0], [0.0079, 0, 0], [0.1, 0, 0]])
    >>> order = nl.rebuild(x, np.full(3, 0.004), np.arange(3))
    >>> nl.count.tolist()
    [1, 0, 0]
    """

    def __init__(self, capacity: int = 24, skin: float = 0.0008):
        self.capacity = int(capacity)
        self.skin = float(skin)
        self.nbr = np.zeros((0, self.capacity), np.int32)
        self.count = np.zeros(0, np.int64)
        self.delta0 = np.zeros((0, self.capacity))
        self.spring = np.zeros((0, self.capacity, 3))
        self.max_index_distance = 0
        self.builds = 0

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
        order, (lo, inv, dims, axis_order, start) = sort_by_cell(position, cell)
        x = np.ascontiguousarray(position[order])
        r = np.ascontiguousarray(radius[order])
        n = len(r)
        nbr = np.empty((n, self.capacity), np.int32)
        count = np.empty(n, np.int64)
        _build_half_list(x, r, self.skin, lo, inv, dims, axis_order, start, nbr, count)
        if n and count.max() > self.capacity:
            worst = int(count.argmax())
            raise CapacityError(
                f"neighbour capacity {self.capacity} per particle exceeded: a particle has "
                f"{int(count[worst])} neighbours within R_i + R_j + skin; raise "
                f"neighbor_capacity (or reduce the skin, {self.skin} m)"
            )
        d0 = np.empty((n, self.capacity))
        xi = np.empty((n, self.capacity, 3))
        _carry_history(
            nbr, count, np.ascontiguousarray(source[order]), self.nbr, self.count,
            self.delta0, self.spring, d0, xi,
        )  # fmt: skip
        self.nbr, self.count, self.delta0, self.spring = nbr, count, d0, xi
        self.max_index_distance = int(_max_index_distance(nbr, count))
        self.builds += 1
        return order

    def arrays(self) -> dict[str, np.ndarray]:
        """List and history arrays by name (for checkpoints)."""
        return {
            "nbr": self.nbr,
            "nbr_count": self.count,
            "nbr_delta0": self.delta0,
            "nbr_spring": self.spring,
        }

    def load_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        """Restore what :meth:`arrays` returned."""
        self.nbr = np.ascontiguousarray(arrays["nbr"])
        self.count = np.ascontiguousarray(arrays["nbr_count"])
        self.delta0 = np.ascontiguousarray(arrays["nbr_delta0"])
        self.spring = np.ascontiguousarray(arrays["nbr_spring"])
        self.max_index_distance = int(_max_index_distance(self.nbr, self.count))
