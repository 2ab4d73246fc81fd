"""Device helpers shared by the CUDA kernels: exclusive prefix sums, fills, row gathers, and
per-block reductions whose partial results the host combines.

The prefix sum is two-level and deterministic: each thread sums a contiguous segment of
``SEGMENT`` items, the segment sums are scanned the same way (recursively), and each segment is
then rescanned from its offset. Integer sums, so the order never matters anyway.
"""

from __future__ import annotations

import numpy as np
from numba import cuda

from soilbin.engine.cuda.runtime import launch

SEGMENT = 256


@cuda.jit(device=True, inline="always")
def block_max(sh, value, part):
    """The largest of the block's threads' *value*s into ``part[block]``, through the block's
    shared array *sh* (one slot a thread); every thread of the block must call it."""
    sh[cuda.threadIdx.x] = value
    cuda.syncthreads()
    if cuda.threadIdx.x == 0:
        most = sh[0]
        for t in range(1, cuda.blockDim.x):
            most = max(most, sh[t])
        part[cuda.blockIdx.x] = most


@cuda.jit
def _segment_sums(a, n, seg, sums):
    for s in range(cuda.grid(1), sums.shape[0], cuda.gridsize(1)):
        acc = 0
        for k in range(s * seg, min(n, (s + 1) * seg)):
            acc += a[k]
        sums[s] = acc


@cuda.jit
def _segment_scan(a, n, seg, offsets, out):
    for s in range(cuda.grid(1), offsets.shape[0] - 1, cuda.gridsize(1)):
        acc = offsets[s]
        for k in range(s * seg, min(n, (s + 1) * seg)):
            out[k] = acc
            acc += a[k]
        if (s + 1) * seg >= n:
            out[n] = acc


@cuda.jit
def fill(a, value):
    """Set every item of the 1-D array *a* to *value*."""
    for i in range(cuda.grid(1), a.shape[0], cuda.gridsize(1)):
        a[i] = value


@cuda.jit
def take1(src, index, dst):
    """dst[i] = src[index[i]] (1-D)."""
    for i in range(cuda.grid(1), index.shape[0], cuda.gridsize(1)):
        dst[i] = src[index[i]]


@cuda.jit
def take2(src, index, dst):
    """dst[i, :] = src[index[i], :] (2-D)."""
    for i in range(cuda.grid(1), index.shape[0], cuda.gridsize(1)):
        k = index[i]
        for c in range(src.shape[1]):
            dst[i, c] = src[k, c]


@cuda.jit
def copy2(src, dst):
    """dst[i, :] = src[i, :] (2-D)."""
    for i in range(cuda.grid(1), src.shape[0], cuda.gridsize(1)):
        for c in range(src.shape[1]):
            dst[i, c] = src[i, c]


def exclusive_scan(pool, a, n: int, name: str = "scan"):
    """Exclusive prefix sum of the int64 device array *a* (length *n*): a device array of
    n + 1 items, the last one the total."""
    out = pool.get(name, n + 1, np.int64)
    _scan_into(pool, a, n, out, name, 0)
    return out


def _scan_into(pool, a, n, out, name, depth):
    nseg = max(1, -(-n // SEGMENT))
    if nseg == 1:
        offsets = pool.get(f"{name}.o{depth}", 2, np.int64)
        launch(fill, 2, offsets, 0)
    else:
        sums = pool.get(f"{name}.s{depth}", nseg, np.int64)
        launch(_segment_sums, nseg, a, n, SEGMENT, sums)
        offsets = pool.get(f"{name}.o{depth}", nseg + 1, np.int64)
        _scan_into(pool, sums, nseg, offsets, name, depth + 1)
    launch(_segment_scan, nseg, a, n, SEGMENT, offsets, out)


def take(pool, name: str, src, index):
    """``src[index]`` for 1-D, 2-D or 3-D device arrays, into pool buffer *name*."""
    n = index.shape[0]
    if src.ndim == 1:
        dst = pool.get(name, n, src.dtype)
        launch(take1, n, src, index, dst)
        return dst
    width = int(np.prod(src.shape[1:]))
    dst = pool.get(name, (n, width), src.dtype)
    launch(take2, n, src.reshape(src.shape[0], width), index, dst)
    return dst.reshape(n, *src.shape[1:])


def read(device_array) -> np.ndarray:
    """A host copy of a device array (waits for the device)."""
    return device_array.copy_to_host()
