"""Parametric shanks: closed-form volumes and areas, rake angle, watertightness, bad input."""

import math

import numpy as np
import pytest
from shapely.geometry import box

from soilbin.errors import InputError
from soilbin.geometry import (
    PAPER_SHARE,
    Share,
    build_bioinspired_shank,
    build_conventional_shank,
    build_share,
    measure_rake_angle,
)
from soilbin.geometry.extrusion import extrude_side_profiles
from soilbin.geometry.shanks import default_claw_edges

L3, L4, T, L2, L1, H = 0.165, 0.040, 0.010, 0.080, 0.025, 0.35


def test_box_share_volume_and_area_match_closed_form():
    share = build_share(35.0, share=Share(length=L3, width=L4, thickness=T))
    nose = T / math.cos(math.radians(35.0))
    assert share.is_watertight
    assert share.volume == pytest.approx(L3 * T * L4, rel=1e-6)
    assert share.area == pytest.approx(2 * L3 * T + (2 * L3 + 2 * nose) * L4, rel=1e-6)


def test_straight_shank_volume_and_area_match_closed_form():
    alpha = math.radians(35.0)
    mesh = build_conventional_shank(35.0)
    plate_area = L2 * (H - L3 * math.sin(alpha) - 0.5 * L2 * math.tan(alpha))
    assert mesh.volume == pytest.approx(L3 * T * L4 + plate_area * L1, rel=1e-6)
    nose = T / math.cos(alpha)
    share_area = 2 * L3 * T + (2 * L3 + 2 * nose) * L4
    back_foot = (L3 * math.cos(alpha) + L2) * math.tan(alpha)
    perimeter = L2 + (H - L3 * math.sin(alpha)) + (H - back_foot) + L2 / math.cos(alpha)
    plate_surface = 2 * plate_area + perimeter * L1
    contact = nose * L1  # the share's back face against the shank front, hidden twice
    assert mesh.area == pytest.approx(share_area + plate_surface - 2 * contact, rel=1e-6)


def test_extruded_box_with_wider_plate_is_union():
    mesh = extrude_side_profiles([(box(0, 0, 0.2, 0.1), 0.04), (box(0.1, 0.05, 0.15, 0.4), 0.02)])
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume == pytest.approx(0.2 * 0.1 * 0.04 + 0.05 * 0.3 * 0.02)


@pytest.mark.parametrize("rake", [15.0, 25.0, 35.0, 45.0, 60.0])
@pytest.mark.parametrize("builder", [build_conventional_shank, build_bioinspired_shank])
def test_built_share_has_requested_rake_and_sound_mesh(builder, rake):
    mesh = builder(rake)
    assert measure_rake_angle(mesh) == pytest.approx(rake, abs=1e-4)
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume > 0  # outward normals
    assert len(mesh.faces) <= 3000
    lo, hi = mesh.bounds
    assert lo[2] == pytest.approx(0.0, abs=1e-9) and hi[0] == pytest.approx(0.0, abs=1e-9)
    assert hi[2] >= 0.35 and lo[1] == pytest.approx(-0.02) and hi[1] == pytest.approx(0.02)
    lowest = mesh.vertices[np.abs(mesh.vertices[:, 2]) < 1e-9]
    assert np.allclose(lowest[:, 0], 0.0)  # the only points at z = 0 are on the tip line x = 0


def test_soil_engaging_faces_face_forward():
    alpha = math.radians(35.0)
    mesh = build_conventional_shank(35.0)
    normals, areas = mesh.face_normals, mesh.area_faces
    share_top = np.all(np.isclose(normals, [math.sin(alpha), 0.0, math.cos(alpha)]), axis=1)
    shank_front = np.all(np.isclose(normals, [1.0, 0.0, 0.0]), axis=1)
    assert areas[share_top].sum() == pytest.approx(L3 * L4)
    nose = T / math.cos(alpha)
    front_height = H - L3 * math.sin(alpha) - nose
    assert areas[shank_front].sum() == pytest.approx(front_height * L1 + nose * L4)


def test_builtin_claw_edges_have_the_chosen_radii_and_chord():
    front, back = default_claw_edges()
    z = np.linspace(0.0, 0.05, 5)
    # the front arc passes through the tip with centre (R1 cos ψ1, R1 sin ψ1), ψ1 = 55°
    cx, cz = 0.145 * math.cos(math.radians(55)), 0.145 * math.sin(math.radians(55))
    assert np.allclose(np.hypot(front(z) - cx, z - cz), 0.145)
    assert front(0.0) == pytest.approx(0.0) and back(0.0) == pytest.approx(0.0)
    assert front(0.34) - back(0.34) == pytest.approx(0.080)


def test_profile_dict_drives_the_bioinspired_band():
    straight = {
        "inner": {"coefficients": [0.0, 0.0]},
        "outer": {"coefficients": [-0.2, -0.01]},
        "length_m": 0.35,
        "width_m": 0.02,
    }
    mesh = build_bioinspired_shank(35.0, straight)
    assert mesh.is_watertight
    upper = mesh.vertices[mesh.vertices[:, 2] > 0.2]
    assert np.abs(upper[:, 1]).max() == pytest.approx(0.01)  # width_m from the profile
    assert upper[:, 0].min() == pytest.approx(-0.2 * 0.35 - 0.01)  # the band's back at its top
    assert mesh.bounds[1][2] == pytest.approx(0.35 + 0.5 * 0.010 / math.cos(math.radians(35)))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"rake_angle_deg": 0.0}, "rake_angle_deg"),
        ({"rake_angle_deg": 90.0}, "rake_angle_deg"),
        ({"rake_angle_deg": -10.0}, "rake_angle_deg"),
        ({"share": {"length": 0.165}}, "share"),
        ({"shank_width": -0.025}, "shank_width"),
        ({"shank_chord": float("nan")}, "shank_chord"),
        ({"shank_length": 0.05}, "shank_length"),
    ],
)
def test_conventional_bad_inputs(kwargs, field):
    with pytest.raises(InputError) as err:
        build_conventional_shank(**kwargs)
    assert err.value.field == field


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"back_radius": 0.05}, "back_radius"),
        ({"tip_angle_deg": 95.0}, "tip_angle_deg"),
        ({"front_radius": -1.0}, "front_radius"),
        ({"profile": {"inner": {"coefficients": []}}}, "profile.inner.coefficients"),
        ({"profile": 3}, "profile"),
        ({"profile": "/nonexistent/profile.json"}, "profile"),
    ],
)
def test_bioinspired_bad_inputs(kwargs, field):
    with pytest.raises(InputError) as err:
        build_bioinspired_shank(**kwargs)
    assert err.value.field == field


def test_crossed_profile_edges_are_refused():
    crossed = {
        "inner": {"coefficients": [-0.2, 0.0]},
        "outer": {"coefficients": [0.0, 0.0]},
        "length_m": 0.35,
        "width_m": 0.025,
    }
    with pytest.raises(InputError, match="front"):
        build_bioinspired_shank(35.0, crossed)


def test_default_share_is_the_papers():
    assert Share() == PAPER_SHARE == Share(length=L3, width=L4, thickness=T)
    assert build_share().volume == pytest.approx(L3 * L4 * T, rel=1e-6)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"length": -0.1}, "share.length"),
        ({"width": 0.0}, "share.width"),
        ({"thickness": float("nan")}, "share.thickness"),
        ({"thickness": "10 mm"}, "share.thickness"),
    ],
)
def test_share_bad_dimensions_name_the_field(kwargs, field):
    with pytest.raises(InputError) as err:
        Share(**kwargs)
    assert err.value.field == field


@pytest.mark.parametrize("builder", [build_conventional_shank, build_bioinspired_shank])
def test_other_share_changes_the_volume_by_the_closed_form(builder):
    # the share is a plate L3 · L4 · t; the shank overlaps it only over the shank's width, so
    # a wider share (same length and thickness) adds exactly L3 · t · (L4' − L4), and the mesh
    # is as wide as the new share
    wide = Share(width=0.060)
    grown = builder(35.0, share=wide).volume - builder(35.0).volume
    assert grown == pytest.approx(L3 * T * (0.060 - L4), rel=1e-6)
    assert build_share(35.0, share=Share(0.2, 0.05, 0.012)).volume == pytest.approx(
        0.2 * 0.05 * 0.012, rel=1e-6
    )
    lo, hi = builder(35.0, share=wide).bounds
    assert (lo[1], hi[1]) == pytest.approx((-0.030, 0.030))
