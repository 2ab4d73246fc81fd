"""Bad input gets a one-line error naming the field, the value and what is allowed."""

import numpy as np
import pytest
import trimesh

from soilbin.engine import ContactOptions, Particles
from soilbin.engine.factory import fill_box, fill_cylinder, size_factors
from soilbin.engine.simulation import Simulation
from soilbin.engine.walls import Cylinder, Motion, TriangleMesh, box_walls
from soilbin.errors import InputError
from soilbin.materials import Interaction, Material, MaterialTable, paper_loam

SOIL = Material("soil", 2000.0, 1e6, 0.4, 46574.0)


def _one_particle():
    return Particles.from_spheres([[0.0, 0, 0.01]], 0.004, 2000.0)


def test_unknown_material_in_a_pair_table():
    with pytest.raises(InputError, match=r"interactions = 'soil-clay'"):
        MaterialTable([SOIL], {("soil", "clay"): Interaction(0.3, 0.5, 0.1)})


def test_radius_must_be_positive():
    with pytest.raises(InputError, match=r"^radius = 0.0 is not allowed: must be > 0"):
        Particles.from_spheres([[0, 0, 0]], 0.0, 2000.0)


@pytest.mark.parametrize("e", [0.0, 1.2, -0.1])
def test_restitution_outside_0_1(e):
    with pytest.raises(InputError, match=r"restitution .* must be in \(0, 1\]"):
        MaterialTable([SOIL], {("soil", "soil"): Interaction(e, 0.5, 0.1)})


def test_negative_friction():
    with pytest.raises(InputError, match=r"static_friction = -0.1 .* >= 0"):
        MaterialTable([SOIL], {("soil", "soil"): Interaction(0.3, -0.1, 0.1)})


def test_time_step_above_the_stable_limit_is_refused():
    with pytest.raises(InputError, match=r"^dt = 0.01 is not allowed: must be in \(0, "):
        Simulation(_one_particle(), paper_loam(), dt=0.01, threads=1)


def test_requested_time_step_below_the_limit_is_used():
    sim = Simulation(_one_particle(), paper_loam(), dt=2e-5, threads=1)
    assert sim.dt == 2e-5
    assert sim.time_step.stable_limit > 2e-5


def test_mesh_without_faces():
    with pytest.raises(InputError, match=r"mesh\[tool\].faces = 0"):
        TriangleMesh("tool", 1, vertices=np.zeros((3, 3)), faces=np.zeros((0, 3), int))


def test_particles_outside_the_domain():
    with pytest.raises(InputError, match=r"particles.position = '1 particles outside the domain'"):
        Simulation(_one_particle(), paper_loam(), threads=1, domain=((0, 0, 0.02), (1, 1, 1)))


def test_particle_material_must_exist():
    p = _one_particle()
    p.material[:] = 5
    with pytest.raises(InputError, match=r"particles.material = 5"):
        Simulation(p, paper_loam(), threads=1)


def test_other_inputs():
    with pytest.raises(InputError, match="cohesion_version"):
        ContactOptions(cohesion_version="V3")
    with pytest.raises(InputError, match="size_distribution"):
        size_factors(10, "lognormal")
    with pytest.raises(InputError, match="threads"):
        Simulation(_one_particle(), paper_loam(), threads=0)
    with pytest.raises(InputError, match=r"cylinder\[pipe\].radius"):
        Cylinder("pipe", 1, radius=-1.0)
    with pytest.raises(InputError, match=r"motion\.schedule\.times"):
        Motion(schedule=([0.0, 0.0], [[0, 0, 0], [1, 0, 0]]))
    with pytest.raises(InputError, match="box"):
        box_walls((0, 0, 0), (1, -1, 1), 1)
    with pytest.raises(InputError, match="count"):
        fill_box((0, 0, 0), (0.02, 0.02, 0.02), 0.008, 2000.0, count=100)
    with pytest.raises(InputError, match="count"):
        fill_cylinder((0, 0), 0.045, (0, 0.1), 0.008, 2000.0, count=100)
    with pytest.raises(InputError, match="radius"):
        fill_cylinder((0, 0), 0.0, (0, 0.1), 0.008, 2000.0)


def test_pairs_without_an_interaction_are_refused_at_set_up():
    steel = Material("steel", 7865.0, 7.9e10, 0.3, 3.8e8)
    table = MaterialTable([SOIL, steel], {("soil", "soil"): Interaction(0.3, 0.5, 0.1)})
    mesh = TriangleMesh.from_trimesh("tool", 1, trimesh.creation.box((0.01, 0.01, 0.01)))
    with pytest.raises(InputError, match="soil-steel"):
        Simulation(_one_particle(), table, [mesh], threads=1)


def test_coincident_particles_stop_the_run_with_a_clear_error():
    p = Particles.from_spheres([[0.05, 0.05, 0.05], [0.05, 0.05, 0.05]], 0.004, 2000.0)
    sim = Simulation(p, paper_loam(), threads=1)
    with pytest.raises(FloatingPointError, match="non-finite at step 1"):
        sim.run(10 * sim.dt, progress=False)
