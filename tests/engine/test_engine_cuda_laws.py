"""The device-compiled laws equal the CPU's on random inputs, for every option set."""

import itertools

import numpy as np
import pytest
from cuda_scenes import needs_cuda
from numba import cuda

from soilbin.engine.cuda.laws import (
    d_apply_rolling_resistance,
    d_closest_point_on_triangle,
    d_rolling_spring_torque,
    d_soil_contact,
)
from soilbin.engine.geometry_kernels import closest_point_on_triangle
from soilbin.engine.laws.cohesion import COHESION_CODES
from soilbin.engine.laws.contact import soil_contact
from soilbin.engine.laws.rolling import apply_rolling_resistance, rolling_spring_torque

pytestmark = needs_cuda


@cuda.jit
def contact_kernel(a, version, dashpot, use_net, mindlin, out):
    for k in range(cuda.grid(1), a.shape[0], cuda.gridsize(1)):
        r = d_soil_contact(a[k, 0], a[k, 1], a[k, 2], a[k, 3], a[k, 4], a[k, 5], a[k, 6],
                           a[k, 7], a[k, 8], a[k, 9], a[k, 10], a[k, 11], a[k, 12], a[k, 13],
                           a[k, 14], a[k, 15], a[k, 16], a[k, 17], a[k, 18], a[k, 19],
                           a[k, 20], a[k, 21], version, dashpot, use_net, mindlin)  # fmt: skip
        for c in range(9):
            out[k, c] = r[c]


@cuda.jit
def rolling_kernel(a, out):
    for k in range(cuda.grid(1), a.shape[0], cuda.gridsize(1)):
        r = d_rolling_spring_torque(
            a[k, 0],
            a[k, 1],
            a[k, 2],
            a[k, 3],
            a[k, 4],
            a[k, 5],
            a[k, 6],
            a[k, 7],
            a[k, 8],
            a[k, 9],
            a[k, 10],
            a[k, 11],
        )
        s = d_apply_rolling_resistance(a[k, 6], a[k, 7], a[k, 8], a[k, 12], a[k, 13],
                                       a[k, 9])  # fmt: skip
        for c in range(3):
            out[k, c] = r[c]
            out[k, 3 + c] = s[c]


@cuda.jit
def closest_kernel(points, tri, out):
    for k in range(cuda.grid(1), points.shape[0], cuda.gridsize(1)):
        r = d_closest_point_on_triangle(points[k, 0], points[k, 1], points[k, 2], tri[k])
        for c in range(4):
            out[k, c] = r[c]


def _contact_inputs(rng, m):
    a = np.empty((m, 22))
    a[:, 0] = rng.uniform(1e-6, 3e-4, m)  # δ
    n = rng.normal(size=(m, 3))
    a[:, 1:4] = n / np.linalg.norm(n, axis=1, keepdims=True)
    a[:, 4:7] = rng.normal(0.0, 0.3, (m, 3))  # relative velocity
    a[:, 7] = a[:, 0] * rng.uniform(0.0, 1.2, m)  # δ0: unloading, reloading, virgin
    a[:, 8:11] = rng.normal(0.0, 2e-5, (m, 3))  # spring, also out of the tangent plane
    a[:, 11] = rng.uniform(0.001, 0.004, m)  # R*
    a[:, 12] = rng.uniform(1e-5, 5e-4, m)  # m*
    a[:, 13] = rng.uniform(0.002, 0.008, m)  # cut-sphere radius
    a[:, 14] = rng.uniform(1e5, 5e5, m)  # 5 min(Y)
    a[:, 15] = rng.uniform(1.0, 30.0, m)  # 1/e²
    a[:, 16] = rng.uniform(0.5, 1.0, m)  # k_t factor
    a[:, 17] = rng.uniform(0.0, 0.2, m)  # damping
    a[:, 18] = rng.uniform(0.0, 1.0, m)  # μ_s
    a[:, 19] = rng.choice([0.0, 1e4, 3e5], m)  # cohesion, up to winning over the repulsion
    a[:, 20] = rng.uniform(1e5, 1e7, m)  # G*
    a[:, 21] = rng.uniform(1e-6, 1e-4, m)  # Δt
    return a


_FLAGS = (False, True)


@pytest.mark.parametrize(
    "version,dashpot,use_net,mindlin",
    list(itertools.product(sorted(COHESION_CODES.values()), _FLAGS, _FLAGS, _FLAGS)),
)
def test_cuda_soil_contact_equals_the_cpu_law(rng, version, dashpot, use_net, mindlin):
    # every cohesion area (V1, V2, V2-half, V2-elastic), dashpot, limit and tangential spring
    a = _contact_inputs(rng, 100)
    out = np.zeros((len(a), 9))
    contact_kernel[2, 4](a, version, dashpot, use_net, mindlin, out)
    want = np.array([soil_contact(*row, version, dashpot, use_net, mindlin) for row in a])
    np.testing.assert_allclose(out, want, rtol=1e-14, atol=1e-300)
    assert (want[:, 0] < 0).any() and (want[:, 1:4] != 0).any()  # cohesion wins somewhere


def test_cuda_rolling_laws_equal_the_cpu_ones(rng):
    m = 200
    a = np.empty((m, 14))
    n = rng.normal(size=(m, 3))
    a[:, 0:3] = rng.normal(0.0, 1e-4, (m, 3))
    a[:, 3:6] = n / np.linalg.norm(n, axis=1, keepdims=True)
    a[:, 6:9] = rng.normal(0.0, 5.0, (m, 3))
    a[:, 9] = rng.uniform(1e-6, 1e-4, m)
    a[:, 10] = rng.uniform(0.0, 1.0, m)
    a[:, 11] = rng.uniform(0.0, 2e-4, m)
    a[:, 12] = rng.uniform(0.0, 1e-3, m)
    a[:, 13] = rng.uniform(1e-9, 1e-8, m)
    out = np.zeros((m, 6))
    rolling_kernel[2, 4](a, out)
    want = np.array([rolling_spring_torque(*r[:12]) + apply_rolling_resistance(
        r[6], r[7], r[8], r[12], r[13], r[9]) for r in a])  # fmt: skip
    np.testing.assert_allclose(out, want, rtol=1e-14, atol=1e-300)


def test_cuda_closest_point_on_triangle_equals_the_cpu_one(rng):
    m = 300
    tri = rng.uniform(-1.0, 1.0, (m, 3, 3))
    points = rng.uniform(-2.0, 2.0, (m, 3))
    out = np.zeros((m, 4))
    closest_kernel[2, 4](points, tri, out)
    want = np.array([closest_point_on_triangle(*p, t) for p, t in zip(points, tri, strict=True)])
    np.testing.assert_allclose(out, want, rtol=1e-14, atol=1e-15)
    assert len(np.unique(want[:, 3])) == 7  # every region: face, vertices, edges
