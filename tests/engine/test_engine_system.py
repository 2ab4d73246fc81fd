"""Whole-engine checks: energy, static equilibrium, mesh force bookkeeping, history across
rebuilds, determinism, capacity, restart."""

import copy

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from soilbin.engine import ContactOptions, Particles
from soilbin.engine.factory import fill_box
from soilbin.engine.geometry_contacts import GeometryContacts
from soilbin.engine.neighbors import NeighborList
from soilbin.engine.simulation import Simulation
from soilbin.engine.walls import Motion, TriangleMesh, box_walls
from soilbin.errors import CapacityError
from soilbin.io.checkpoint import load_checkpoint, save_checkpoint
from soilbin.materials import paper_loam


def _potential_energy(sim, yield_strength, lo, hi):
    p = sim.particles
    x, r = p.position, p.radius
    pairs = cKDTree(x).query_pairs(2 * r.max(), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    delta = r[i] + r[j] - np.linalg.norm(x[j] - x[i], axis=1)
    on = delta > 0
    r_star = r[i] * r[j] / (r[i] + r[j])
    pe = np.sum(0.5 * 5 * r_star[on] * yield_strength * delta[on] ** 2)
    for axis in range(3):
        for gap in (x[:, axis] - lo[axis], hi[axis] - x[:, axis]):
            d = r - gap
            pe += np.sum(0.5 * 5 * r[d > 0] * yield_strength * d[d > 0] ** 2)
    return pe


def test_energy_drift_elastic_frictionless_cohesionless(table_factory, rng):
    lo, hi = np.zeros(3), np.full(3, 0.06)
    p = fill_box(lo, hi, 0.008, 2000.0, spacing_factor=1.6, seed=3)
    p.velocity[:] = rng.normal(0, 0.05, p.velocity.shape)
    table = table_factory(e=1.0, mu=0.0, mu_r=0.0, k=0.0, damping=0.0)
    # Verlet's energy error is O((ω Δt)²) inside each contact: 200 steps per contact period
    sim = Simulation(p, table, box_walls(lo, hi, 1, open_top=False), gravity=(0, 0, 0),
                     threads=1, steps_per_contact_period=200)  # fmt: skip
    y = table.materials[0].yield_strength
    e0 = sim.kinetic_energy() + _potential_energy(sim, y, lo, hi)
    for _ in range(10_000):
        sim.step()
    e1 = sim.kinetic_energy() + _potential_energy(sim, y, lo, hi)
    assert sim.neighbors.builds > 5  # the list was rebuilt along the way
    assert abs(e1 - e0) / e0 < 1e-4


@pytest.fixture(scope="module")
def settled_bed():
    """A small cohesive bed of the paper's soil, settled in a frictionless-walled box."""
    from soilbin.materials import Interaction, MaterialTable

    base = paper_loam()
    table = MaterialTable(
        base.materials,
        {("soil", "soil"): base.interaction("soil", "soil"),
         ("soil", "steel"): Interaction(0.3, 0.0, 0.0, 0.0)},
    )  # fmt: skip
    lo, hi = (0.0, 0.0, 0.0), (0.08, 0.08, 0.12)
    p = fill_box(lo, hi, 0.008, 2000.0, seed=7)
    sim = Simulation(p, table, box_walls(lo, hi, 1), threads=1)
    sim.run(0.5, progress=False)
    return sim


def test_settled_bed_rests_its_weight_on_the_floor(settled_bed):
    sim = settled_bed
    weight = float(sim.state.mass.sum() * 9.81)
    # HSCM reloading below the K1 line is elastic, so a bed rings for a long time: average
    # over 0.2 s, many periods (the momentum left, ~KE-sized, is < 0.5 % of W·T)
    series = sim.forces.as_arrays()
    window = series["time"] > sim.time - 0.2
    floor = series["bin-floor"][window, 2].mean()
    assert -floor == pytest.approx(weight, rel=0.01)


def _pressed_bed(settled_bed, size=(0.05, 0.03, 0.01), at=(0.03, 0.04, 0.002),
                 velocity=(0.2, 0, -0.3)):  # fmt: skip
    """The settled bed with a box plate of *size* (m) placed *at* (x, y, height above the bed
    top) and moving at *velocity* (m/s)."""
    sim = copy.deepcopy(settled_bed)
    top = float((sim.state.position[:, 2] + sim.state.radius).max())
    plate = trimesh.creation.box(size)
    plate.apply_translation((at[0], at[1], top + at[2]))
    mesh = TriangleMesh.from_trimesh("plate", 1, plate, Motion(velocity=velocity))
    return Simulation(sim.particles, sim.materials, [*sim.geometry.geometries, mesh], threads=1)


def test_force_on_a_pressed_plate_is_the_sum_of_its_particle_contact_forces(settled_bed):
    pressed = _pressed_bed(settled_bed, (0.05, 0.05, 0.01), (0.04, 0.04, 0.005), (0, 0, -0.05))
    mesh = pressed.geometry.meshes[0]
    pressed.run(0.15, progress=False)
    g = pressed.geometry.index["plate"]
    assert pressed.geometry.last[g, 6] > 5  # several particles under the plate
    # recompute the same step's plate contacts alone and sum the forces on the particles
    alone = GeometryContacts([mesh])
    alone.load_arrays(copy.deepcopy(pressed.geometry.arrays()))
    alone.last = np.zeros((1, 7))
    both = copy.deepcopy(pressed)
    p = {k: v.copy() for k, v in pressed._p.items()}  # white-box: the engine arrays
    for key in ("force", "torque", "rolling"):
        p[key][:] = 0.0
        both._p[key][:] = 0.0
    on_plate = both.geometry.add_forces(both._p, both.time, both.dt, both.tables, both.options)
    alone.add_forces(p, pressed.time, pressed.dt, pressed.tables, pressed.options)
    assert on_plate[g, 2] > 0.0  # pushed up by the bed
    np.testing.assert_allclose(-p["force"].sum(axis=0), on_plate[g, :3], rtol=1e-12, atol=1e-15)


def test_history_follows_its_pair_across_a_rebuild_and_flips_with_its_orientation():
    far = [-0.005, 0.2, 0.0]  # sets the grid origin so the pair sits in two cells
    x = np.array([[0.0, 0, 0], [0.0079, 0, 0], far])
    radius = np.full(3, 0.004)
    nl = NeighborList(capacity=4, skin=0.001)
    order = nl.rebuild(x, radius, np.full(3, -1))
    assert order.tolist() == [0, 1, 2] and nl.row_lengths().tolist() == [1, 0, 0]
    nl.delta0[0] = 7e-5
    nl.spring[0] = [1e-6, 2e-6, 3e-6]
    # the pair swaps sides: particle 1 is now left of particle 0
    swapped = np.array([[0.0079, 0, 0], [0.0, 0, 0], far])
    order = nl.rebuild(swapped, radius, np.arange(3))
    assert order.tolist() == [1, 0, 2]
    assert nl.delta0[0] == 7e-5
    np.testing.assert_array_equal(nl.spring[0], [-1e-6, -2e-6, -3e-6])


def test_rebuilding_every_step_gives_the_same_trajectory(settled_bed):
    base = copy.deepcopy(settled_bed)
    other = copy.deepcopy(settled_bed)
    for sim in (base, other):
        # shear the bed against the walls
        sim.set_velocity(sim.state.velocity + np.array([0.01, 0.0, 0.0]))
    for _ in range(300):
        base.step()
        other._rebuild(np.arange(other.n, dtype=np.int64))
        other.step()
    a = base.state.position[np.argsort(base.state.ids)]
    b = other.state.position[np.argsort(other.state.ids)]
    np.testing.assert_allclose(a, b, atol=1e-12)


def _small_run(threads):
    lo, hi = (0.0, 0.0, 0.0), (0.05, 0.05, 0.08)
    p = fill_box(lo, hi, 0.008, 2000.0, seed=11)
    sim = Simulation(p, paper_loam(), box_walls(lo, hi, 1), threads=threads)
    sim.run(0.05, progress=False)
    return sim


def test_seeded_runs_are_bitwise_identical_whatever_the_threads():
    a, b, c = _small_run(1), _small_run(1), _small_run(2)
    np.testing.assert_array_equal(a.state.position, b.state.position)
    np.testing.assert_array_equal(a.state.position, c.state.position)
    np.testing.assert_array_equal(
        a.forces.as_arrays()["bin-floor"], c.forces.as_arrays()["bin-floor"]
    )


def test_each_simulation_steps_on_its_own_thread_count_and_leaves_the_process_s_alone():
    import numba

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs two Numba threads")
    before = numba.get_num_threads()
    one, two = _small_run(1), _small_run(2)
    assert numba.get_num_threads() == before  # neither constructor nor run changed it
    seen = []
    for sim in (one, two, one):
        sim.add_recorder(lambda s: seen.append(numba.get_num_threads()), sim.dt)
        sim.step()
        sim.recorders.clear()
    assert seen == [1, 2, 1]
    assert numba.get_num_threads() == before


def test_neighbour_capacity_overflow_raises_naming_the_capacity():
    g = np.arange(4) * 0.0079
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    p = Particles.from_spheres(x, 0.004, 2000.0)
    with pytest.raises(CapacityError, match=r"capacity 2 .*run\.neighbor_capacity"):
        Simulation(p, paper_loam(), gravity=(0, 0, 0), neighbor_capacity=2, threads=1)


@pytest.mark.parametrize("rolling_model", ["A", "C"])
def test_restart_from_a_checkpoint_reproduces_the_uninterrupted_run(tmp_path, rolling_model):
    lo, hi = (0.0, 0.0, 0.0), (0.05, 0.05, 0.08)
    p = fill_box(lo, hi, 0.008, 2000.0, seed=5)
    options = ContactOptions(rolling_model=rolling_model)

    def scene():
        return Simulation(p.take(np.arange(len(p))), paper_loam(), box_walls(lo, hi, 1),
                          threads=1, options=options)  # fmt: skip

    whole = scene()
    whole.run(0.04, progress=False)
    first = scene()
    first.run(0.02, progress=False)
    save_checkpoint(tmp_path / "state.h5", first.state_arrays(), first.state_meta())
    arrays, meta = load_checkpoint(tmp_path / "state.h5")
    second = scene()
    second.load_state(arrays, meta)
    second.run(0.04 - second.time, progress=False)
    assert second.steps == whole.steps
    np.testing.assert_array_equal(second.state.position, whole.state.position)
    np.testing.assert_array_equal(second.state.angular_velocity, whole.state.angular_velocity)


def test_half_list_holds_every_pair_within_the_cutoff_exactly_once(rng):
    x = rng.uniform(0.0, 0.06, (600, 3)) * [1.0, 0.5, 0.8]
    radius = rng.uniform(0.0035, 0.0045, 600)
    nl = NeighborList(capacity=40, skin=0.001)
    order = nl.rebuild(x, radius, np.full(600, -1))
    xs, rs = x[order], radius[order]
    rows = np.repeat(np.arange(600), nl.row_lengths())
    listed = {(int(i), int(j)) for i, j in zip(rows, nl.nbr, strict=True)}
    assert len(listed) == len(nl.nbr) and all(i < j for i, j in listed)
    candidates = cKDTree(xs).query_pairs(2 * rs.max() + 0.001, output_type="ndarray")
    gap = np.linalg.norm(xs[candidates[:, 1]] - xs[candidates[:, 0]], axis=1)
    within = gap < rs[candidates[:, 0]] + rs[candidates[:, 1]] + 0.001
    assert listed == {(int(i), int(j)) for i, j in candidates[within]}


def test_geometry_visits_every_particle_that_could_touch_it(settled_bed):
    near = _pressed_bed(settled_bed)
    everyone = _pressed_bed(settled_bed)
    everyone.geometry.skin = 1.0  # a 1.5 m margin: every particle is near every geometry
    near.run(0.05, progress=False)
    everyone.run(0.05, progress=False)
    assert len(near.geometry.near) < near.n < len(everyone.geometry.near) + 1
    g = near.geometry.index["plate"]
    assert near.geometry.last[g, 6] > 5  # the plate is in the bed
    np.testing.assert_array_equal(near.state.position, everyone.state.position)
    np.testing.assert_array_equal(near.state.angular_velocity, everyone.state.angular_velocity)


def test_deferring_the_closing_half_kick_leaves_the_trajectory_unchanged(settled_bed):
    ran = _pressed_bed(settled_bed)
    stepped = _pressed_bed(settled_bed)
    ran.run(100 * ran.dt, progress=False)
    for _ in range(100):
        stepped.step()
    assert ran.steps == stepped.steps == 100
    for key in ("position", "velocity", "angular_velocity"):
        np.testing.assert_array_equal(getattr(ran.state, key), getattr(stepped.state, key))


def _wall_history_by_id(sim):
    g = sim.geometry
    ids = sim.state.ids[g.rows]
    return {
        int(i): (int(c), np.concatenate([k[:c], d[:c]])) for i, c, k, d in
        zip(ids, g.count, g.key.astype(float), g.delta0, strict=True)
    }  # fmt: skip


def test_wall_contact_history_follows_its_particle_through_deletion(settled_bed):
    sim = copy.deepcopy(settled_bed)
    before = _wall_history_by_id(sim)
    assert sum(c for c, _ in before.values()) > 20  # particles on the floor and walls
    top = float(np.median(sim.state.position[:, 2]))
    removed = sim.delete_above(top)
    assert removed > 0
    after = _wall_history_by_id(sim)
    survivors = set(sim.state.ids.tolist())
    for pid, (c, keys_and_overlaps) in before.items():
        if pid in survivors and c:
            assert after[pid][0] == c
            np.testing.assert_array_equal(after[pid][1], keys_and_overlaps)


def test_geometry_history_of_the_first_checkpoint_format_loads():
    g = GeometryContacts(box_walls((0, 0, 0), (0.1, 0.1, 0.1), 1))
    count = np.array([0, 2, 0, 1])
    spring = np.arange(4 * 6 * 3, dtype=float).reshape(4, 6, 3)
    g.load_arrays({"geo_count": count, "geo_key": np.ones((4, 6), np.int64),
                   "geo_delta0": np.zeros((4, 6)), "geo_spring": spring,
                   "geo_last": np.zeros((5, 7))})  # fmt: skip
    assert g.rows.tolist() == [1, 3] and g.count.tolist() == [2, 1]
    np.testing.assert_array_equal(g.spring[1], spring[3])


def _pair_springs_by_ids(sim):
    nl, ids = sim.neighbors, sim.state.ids
    rows = np.repeat(np.arange(sim.n), nl.row_lengths())
    return {(int(ids[i]), int(ids[j])): xi.copy()
            for i, j, xi in zip(rows, nl.nbr, nl.spring, strict=True) if xi.any()}  # fmt: skip


def test_deleting_particles_leaves_the_survivors_springs_as_the_step_made_them(settled_bed):
    sim = copy.deepcopy(settled_bed)
    sim.set_velocity(sim.state.velocity + np.array([0.01, 0.0, 0.0]))  # sliding: springs change
    sim.run(20 * sim.dt, progress=False)
    before = _pair_springs_by_ids(sim)
    assert len(before) > 100
    sim.delete_above(float(np.median(sim.state.position[:, 2])))
    after = _pair_springs_by_ids(sim)
    kept = [key for key in before if key in after or key[::-1] in after]
    assert len(kept) > 50
    for a, b in kept:
        spring = after[(a, b)] if (a, b) in after else -after[(b, a)]
        np.testing.assert_array_equal(spring, before[(a, b)])


def _box_with_probe(probe_at, probe_size=0.01, seed=3):
    """A settled box of soil and a small still cube, the geometry freezing watches."""
    lo, hi = (0.0, 0.0, 0.0), (0.12, 0.06, 0.06)
    p = fill_box(lo, hi, 0.008, 2000.0, seed=seed, method="random")
    cube = trimesh.creation.box((probe_size,) * 3)
    cube.apply_translation(probe_at)
    probe = TriangleMesh.from_trimesh("probe", 1, cube)
    sim = Simulation(p, paper_loam(), [*box_walls(lo, (0.12, 0.06, 0.2), 1), probe], threads=1)
    sim.run(0.15, progress=False)
    return sim


def test_frozen_particles_hold_still_and_keep_their_history():
    from soilbin.engine.freezing import Freezing

    sim = _box_with_probe((0.01, 0.03, 0.19))  # far above the soil
    frozen = sim.freeze(Freezing(("probe",), wake_distance=0.0))
    assert frozen == sim.n and sim.active_count == 0
    x0 = sim.state.position.copy()
    d0, xi0 = sim.neighbors.delta0.copy(), sim.neighbors.spring.copy()
    sim.run(0.01, progress=False)
    np.testing.assert_array_equal(sim.state.position, x0)
    np.testing.assert_array_equal(sim.neighbors.delta0, d0)  # no rebuild: nothing moved
    np.testing.assert_array_equal(sim.neighbors.spring, xi0)
    assert not sim.state.velocity.any()


def test_freezing_nothing_changes_nothing():
    from soilbin.engine.freezing import Freezing

    a, b = _box_with_probe((0.06, 0.03, 0.1)), _box_with_probe((0.06, 0.03, 0.1))
    assert b.freeze(Freezing(("probe",), wake_distance=1.0)) == 0  # the box reaches everyone
    a.run(0.02, progress=False)
    b.run(0.02, progress=False)
    np.testing.assert_array_equal(a.state.position, b.state.position)


def test_frozen_soil_wakes_where_moving_soil_touches_it():
    from soilbin.engine.freezing import Freezing

    sim = _box_with_probe((0.02, 0.03, 0.03), probe_size=0.004)
    sim.freeze(Freezing(("probe",), wake_distance=0.01, wake_speed=1e-4, check_interval=1))
    awake = sim.active_count
    assert 0 < awake < sim.n
    sim.set_velocity([0.0, 0.0, 0.05])  # the awake soil is kicked
    sim.run(0.002, progress=False)
    assert sim.active_count > awake  # its frozen neighbours woke


def test_a_bed_crushed_past_40_neighbours_keeps_running_as_with_wide_rows():
    """A plate drives down into a box of soil until particles have more than 40 neighbours
    within R_i + R_j + skin; the rows grow, and the run equals one started with a fixed capacity
    wide enough from the start (and a fixed capacity too small stops it, naming the setting)."""
    lo, hi = (0.0, 0.0, 0.0), (0.06, 0.06, 0.1)
    p = fill_box(lo, hi, 0.008, 2000.0, seed=2, method="random")
    plate = trimesh.creation.box((0.07, 0.07, 0.01))
    plate.apply_translation((0.03, 0.03, 0.106))
    skin = 0.006

    def scene(capacity):
        tool = TriangleMesh.from_trimesh("plate", 1, plate, Motion(velocity=(0, 0, -2.0)))
        return Simulation(p.take(np.arange(len(p))), paper_loam(), [*box_walls(lo, hi, 1), tool],
                          threads=1, skin=skin, neighbor_capacity=capacity)  # fmt: skip

    grown, wide = scene(None), scene(400)
    grown.run(0.04, progress=False)
    wide.run(0.04, progress=False)
    half = np.diff(grown.neighbors.start)
    assert int(half.max()) > 16  # the search rows had to widen
    x, r = grown.state.position, grown.state.radius
    tree = cKDTree(x)
    pairs = tree.query_pairs(2 * r.max() + skin, output_type="ndarray")
    close = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1) < (
        r[pairs[:, 0]] + r[pairs[:, 1]] + skin
    )
    around = np.bincount(pairs[close].ravel(), minlength=len(r))
    assert around.max() > 40  # crushed: more than 40 neighbours within R_i + R_j + skin
    np.testing.assert_array_equal(grown.state.position, wide.state.position)
    np.testing.assert_array_equal(grown.neighbors.delta0, wide.neighbors.delta0)
    with pytest.raises(CapacityError, match=r"run\.neighbor_capacity"):
        scene(int(half.max()) - 1).run(0.04, progress=False)


def test_geometry_contact_slots_grow_for_a_particle_touching_many_features():
    from soilbin.engine.walls import Plane

    directions = [(np.cos(a) * np.sin(b), np.sin(a) * np.sin(b), np.cos(b))
                  for a in np.linspace(0, 2 * np.pi, 5)[:-1] for b in (0.6, 1.2, 2.0)]  # fmt: skip
    planes = [Plane(f"p{k}", 1, point=tuple(-0.0035 * np.array(d)), normal=d)
              for k, d in enumerate(directions)]  # fmt: skip

    def scene(capacity):
        p = Particles.from_spheres([[0.0, 0.0, 0.0]], 0.004, 2000.0, velocity=[[0.01, 0, 0]])
        return Simulation(p, paper_loam(), planes, gravity=(0, 0, 0), threads=1,
                          geometry_capacity=capacity)  # fmt: skip

    grown, wide = scene(None), scene(32)
    grown.run(0.002, progress=False)
    wide.run(0.002, progress=False)
    assert grown.geometry.capacity >= 12 and grown.geometry.count.max() == 12
    np.testing.assert_array_equal(grown.state.position, wide.state.position)
    np.testing.assert_array_equal(grown.forces.as_arrays()["p0"], wide.forces.as_arrays()["p0"])
    with pytest.raises(CapacityError, match=r"run\.geometry_capacity"):
        scene(6)
