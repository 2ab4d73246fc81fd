"""The vectorised pair kernel against the scalar contact law, contact by contact."""

import numpy as np
import pytest

from soilbin.engine.contacts import pair_forces
from soilbin.engine.laws.contact import soil_contact
from soilbin.engine.laws.rolling import (
    rolling_damping_torque,
    rolling_inertia,
    rolling_spring_torque,
)
from soilbin.engine.neighbors import NeighborList
from soilbin.engine.options import ContactOptions
from soilbin.materials import Interaction, Material, MaterialTable


def _table():
    soil = Material("soil", 2000.0, 1.0e6, 0.4, 46574.0)
    clay = Material("clay", 1800.0, 1.0e6, 0.4, 30000.0)
    return MaterialTable(
        [soil, clay],
        {
            ("soil", "soil"): Interaction(0.208, 0.6, 0.29, 11862.0, damping_factor=0.05),
            ("soil", "clay"): Interaction(0.4, 0.5, 0.1, 5000.0, damping_factor=0.1),
            ("clay", "clay"): Interaction(0.6, 0.3, 0.2, 0.0, damping_factor=0.02),
        },
    )


def _scalar_forces(p, nl, tables, dt, options):
    """The same forces from the scalar law, one listed pair at a time."""
    n = len(p["radius"])
    force, torque, rolling = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n)
    d0_new, xi_new = np.zeros_like(nl.delta0), np.zeros_like(nl.spring)
    x, v, w, r, m, mat = (p[k] for k in ("position", "velocity", "angular_velocity", "radius",
                                          "mass", "material"))  # fmt: skip
    for i in range(n):
        for e in range(nl.start[i], nl.start[i + 1]):
            j = nl.nbr[e]
            d_vec = x[j] - x[i]
            d = np.linalg.norm(d_vec)
            if d >= r[i] + r[j]:
                continue
            if not (p["active"][i] or p["active"][j]):  # two frozen particles: kept as it was
                d0_new[e], xi_new[e] = nl.delta0[e], nl.spring[e]
                continue
            nrm = d_vec / d
            delta = r[i] + r[j] - d
            r_star = r[i] * r[j] / (r[i] + r[j])
            m_star = m[i] * m[j] / (m[i] + m[j])
            ai, aj = r[i] - 0.5 * delta, r[j] - 0.5 * delta
            vc = v[i] - v[j] + np.cross(ai * w[i] + aj * w[j], nrm)
            a, b = mat[i], mat[j]
            out = soil_contact(
                delta, *nrm, *vc, nl.delta0[e], *nl.spring[e, :3], r_star, m_star, 2 * r_star,
                tables["k1_per_radius"][a, b], tables["inv_e2"][a, b],
                tables["kt_factor"][a, b], tables["damping"][a, b], tables["mu_s"][a, b],
                tables["cohesion"][a, b], tables["g_star"][a, b], dt, options.cohesion_code,
                options.normal_dashpot, options.limits_use_net_force, options.tangential_mindlin,
            )  # fmt: skip
            fnet, ft, flim = out[0], np.array(out[1:4]), out[8]
            d0_new[e], xi_new[e, :3] = out[4], out[5:8]
            f = -fnet * nrm + ft
            force[i] += f
            force[j] -= f
            t = np.cross(nrm, ft)
            torque[i] += ai * t
            torque[j] += aj * t
            mu_r = tables["mu_r"][a, b]
            if options.rolling_spring:
                kr = 2.25 * tables["k1_per_radius"][a, b] * r_star * mu_r**2 * r_star**2
                limit = mu_r * r_star * flim
                moment = np.array(rolling_spring_torque(*nl.spring[e, 3:], *nrm, *(w[i] - w[j]),
                                                        dt, kr, limit))  # fmt: skip
                xi_new[e, 3:] = moment
                inertia = 1 / (1 / rolling_inertia(m[i], r[i]) + 1 / rolling_inertia(m[j], r[j]))
                moment = moment + rolling_damping_torque(
                    *moment, *nrm, *(w[i] - w[j]), kr, inertia, options.rolling_damping, limit
                )
                torque[i] += moment
                torque[j] -= moment
            else:
                rolling[i] += mu_r * flim * ai
                rolling[j] += mu_r * flim * aj
    return force, torque, rolling, d0_new, xi_new


@pytest.mark.parametrize("materials", ["one", "two"])
@pytest.mark.parametrize(
    "options",
    [
        ContactOptions(rolling_model="A"),
        ContactOptions("V1", True, True, "A"),
        ContactOptions(),
        ContactOptions(rolling_damping=0.0),
        ContactOptions("V2-elastic", tangential_model="mindlin"),
        ContactOptions("V2-half"),
    ],
)
@pytest.mark.parametrize("frozen", [0.0, 0.6])
def test_vectorised_pair_kernel_equals_the_scalar_law(materials, options, frozen, rng):
    n = 900
    x = rng.uniform(0.0, [0.09, 0.06, 0.06], (n, 3))  # dense enough for many overlaps
    radius = rng.uniform(0.0038, 0.0042, n)
    p = {
        "position": x, "radius": radius, "mass": 2000.0 * 4 / 3 * np.pi * radius**3,
        "velocity": rng.normal(0, 0.05, (n, 3)), "angular_velocity": rng.normal(0, 5, (n, 3)),
        "material": (rng.integers(0, 2, n) if materials == "two" else np.zeros(n)).astype(
            np.int32),
        "force": np.zeros((n, 3)), "torque": np.zeros((n, 3)), "rolling": np.zeros(n),
        "active": rng.uniform(size=n) >= frozen,
    }  # fmt: skip
    nl = NeighborList(capacity=40, skin=0.0006, history_width=options.history_width)
    order = nl.rebuild(x, radius, np.full(n, -1))
    for k in ("position", "radius", "mass", "velocity", "angular_velocity", "material"):
        p[k] = np.ascontiguousarray(p[k][order])
    nl.delta0[:] = rng.uniform(0.0, 2e-5, len(nl.delta0))  # some plastic history
    nl.spring[:, :3] = rng.normal(0.0, 1e-6, (len(nl.spring), 3))  # some tangential springs
    nl.spring[:, 3:] = rng.normal(0.0, 1e-9, (len(nl.spring), nl.spring.shape[1] - 3))
    tables = _table().pair_arrays()
    dt = 4.7e-5
    expected = _scalar_forces(p, nl, tables, dt, options)
    contacts = pair_forces(p, nl, tables, dt, options, threads=2)
    assert contacts > 1000  # enough contacts to fill several blocks and a padded tail
    scale = np.abs(expected[0]).max()
    np.testing.assert_allclose(p["force"], expected[0], rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(p["torque"], expected[1], rtol=0, atol=1e-12 * scale * 0.004)
    np.testing.assert_allclose(p["rolling"], expected[2], rtol=0, atol=1e-12 * scale * 0.004)
    np.testing.assert_allclose(nl.delta0, expected[3], rtol=1e-12, atol=1e-22)
    np.testing.assert_allclose(nl.spring, expected[4], rtol=1e-10, atol=1e-20)
