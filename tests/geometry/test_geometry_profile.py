"""Claw photo → profile: recovery of a known synthetic claw, scale, c-point, fits, bad input."""

import json

import numpy as np
import pytest
import trimesh

from soilbin.errors import InputError
from soilbin.geometry.images import draw_synthetic_claw
from soilbin.geometry.profile import (
    extract_claw_profile,
    fit_edge_polynomial,
    measure_scale,
    segment_claw,
    write_profile_outputs,
)


@pytest.fixture(scope="module")
def claw():
    return draw_synthetic_claw(scale_m_per_px=1e-4, seed=3)


def _rms_mm(fit_coefficients, truth_coefficients, claw_length, length=0.35):
    k = length / claw_length
    z = np.linspace(0.0, length, 300)
    truth = k * np.polyval(truth_coefficients, z / k)
    return 1e3 * np.sqrt(np.mean((np.polyval(fit_coefficients, z) - truth) ** 2))


def test_known_profile_is_recovered_within_1_mm_rms(claw):
    p = extract_claw_profile(
        claw.image, claw.ref_points_px, claw.ref_distance_m, c_point=claw.c_point_px
    )
    assert p.scale_m_per_px == pytest.approx(claw.scale_m_per_px, rel=1e-9)
    assert p.claw_length_m == pytest.approx(claw.claw_length_m, rel=0.01)
    for fit, truth in ((p.inner, claw.inner_coefficients), (p.outer, claw.outer_coefficients)):
        assert fit.r2 >= 0.995 and fit.degree == 2
        assert _rms_mm(fit.coefficients, truth, claw.claw_length_m) < 1.0
    assert np.hypot(p.tip_px[0] - claw.tip_px[0], p.tip_px[1] - claw.tip_px[1]) < 3.0


def test_c_point_is_detected_and_reported(claw):
    p = extract_claw_profile(claw.image, claw.ref_points_px, claw.ref_distance_m)
    assert p.c_point_detected
    assert abs(p.c_point_px[1] - claw.c_point_px[1]) < 8.0
    assert abs(p.c_point_px[0] - claw.c_point_px[0]) < 3.0
    assert _rms_mm(p.inner.coefficients, claw.inner_coefficients, claw.claw_length_m) < 1.5


def test_a_lower_c_point_keeps_only_the_claw_below_it(claw):
    tip_row, c_row = claw.tip_px[1], claw.c_point_px[1]
    half = (claw.c_point_px[0], 0.5 * (tip_row + c_row))
    # over half the claw a straight line already reaches R² = 0.995 on the outer edge and puts
    # the tip 7 px off, so ask for a tighter fit here
    p = extract_claw_profile(
        claw.image, claw.ref_points_px, claw.ref_distance_m, c_point=half, r2_min=0.9999
    )
    assert p.claw_length_m == pytest.approx(0.5 * claw.claw_length_m, rel=0.02)
    assert p.inner_px[:, 1].min() >= half[1]


@pytest.mark.parametrize("suffix", [".png", ".jpg"])
def test_png_and_jpeg_files_work_and_outputs_are_written(tmp_path, suffix):
    claw = draw_synthetic_claw(tmp_path / f"claw{suffix}", scale_m_per_px=2e-4, seed=1)
    image = tmp_path / f"claw{suffix}"
    p = extract_claw_profile(
        image, claw.ref_points_px, claw.ref_distance_m, c_point=claw.c_point_px, sigma=2**0.5
    )
    assert _rms_mm(p.inner.coefficients, claw.inner_coefficients, claw.claw_length_m) < 1.5
    paths = write_profile_outputs(p, image, tmp_path / "out")
    data = json.loads(paths["profile"].read_text())
    assert {"scale_m_per_px", "inner", "outer", "length_m", "width_m"} <= set(data)
    assert set(data["inner"]) == {"degree", "coefficients", "r2"}
    assert len(data["inner"]["coefficients"]) == data["inner"]["degree"] + 1
    band = trimesh.load(paths["mesh"])
    assert band.is_watertight and band.volume > 0
    assert band.extents[1] == pytest.approx(0.025) and band.extents[2] == pytest.approx(0.35)
    assert paths["figure"].stat().st_size > 10_000


def test_mirrored_claw_with_facing_left_gives_the_same_profile(claw):
    mirrored = claw.image[:, ::-1]
    width = claw.image.shape[1] - 1
    x1, y1, x2, y2 = claw.ref_points_px
    c_col, c_row = claw.c_point_px
    right = extract_claw_profile(
        claw.image, claw.ref_points_px, claw.ref_distance_m, c_point=claw.c_point_px
    )
    left = extract_claw_profile(
        mirrored,
        (width - x1, y1, width - x2, y2),
        claw.ref_distance_m,
        c_point=(width - c_col, c_row),
        facing="left",
    )
    assert np.allclose(left.inner.coefficients, right.inner.coefficients, atol=2e-3)


def test_degree_is_raised_until_r2_is_reached():
    z = np.linspace(0.0, 1.0, 200)
    poly, r2 = fit_edge_polynomial(z, np.sin(3.0 * z), r2_min=0.999999)
    assert poly.degree() > 2 and r2 >= 0.999999
    with pytest.raises(InputError, match="R²") as err:
        fit_edge_polynomial(z, np.sign(z - 0.5), max_degree=3, edge="inner")
    assert err.value.field == "max_degree"


def test_scale_from_reference_points():
    assert measure_scale((10.0, 10.0, 13.0, 14.0), 0.01) == pytest.approx(0.002)
    with pytest.raises(InputError):
        measure_scale((1.0, 1.0, 1.0, 1.0), 0.01)
    with pytest.raises(InputError):
        measure_scale((0.0, 0.0, 1.0, 1.0), -0.01)


def test_segmentation_fills_holes_and_handles_light_claws():
    dark = np.full((60, 60), 0.9)
    dark[10:50, 20:40] = 0.1
    dark[25:30, 25:30] = 0.95  # a bright reference mark inside the claw
    mask, _ = segment_claw(dark, morph_radius_px=0)
    assert mask.sum() == 40 * 20
    light, _ = segment_claw(1.0 - dark, threshold=0.5, morph_radius_px=0)
    assert np.array_equal(light, mask)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"threshold": 1.5}, "threshold"),
        ({"facing": "up"}, "facing"),
        ({"length": -0.35}, "length"),
        ({"sigma": 0.0}, "sigma"),
        ({"c_point": (10.0, 1e6)}, "c_point"),
        ({"ref_distance": 0.0}, "ref_distance"),
    ],
)
def test_bad_profile_inputs(claw, kwargs, field):
    args = {"ref_distance": claw.ref_distance_m, **kwargs}
    ref = args.pop("ref_distance")
    with pytest.raises(InputError) as err:
        extract_claw_profile(claw.image, claw.ref_points_px, ref, **args)
    assert err.value.field == field


def test_unreadable_image_is_an_input_error(tmp_path):
    bad = tmp_path / "claw.png"
    bad.write_text("not an image")
    with pytest.raises(InputError) as err:
        extract_claw_profile(bad, (0.0, 0.0, 1.0, 1.0), 0.01)
    assert err.value.field == "image"
