import math

import pytest

from soilbin.calibration.friction import friction_from_incline
from soilbin.errors import InputError


def test_tangent_of_known_angles():
    result = friction_from_incline([0.0, 45.0, 60.0])
    assert result.coefficients == pytest.approx((0.0, 1.0, math.sqrt(3.0)), rel=1e-12)
    mean = (1.0 + math.sqrt(3.0)) / 3.0
    assert result.mean == pytest.approx(mean, rel=1e-12)
    sd = math.sqrt(sum((m - mean) ** 2 for m in (0.0, 1.0, math.sqrt(3.0))) / 2)
    assert result.std == pytest.approx(sd, rel=1e-12)
    assert result.mean_angle_deg == pytest.approx(math.degrees(math.atan(mean)))


def test_single_test_has_undefined_sd_and_json_null():
    result = friction_from_incline([35.37])
    assert math.isnan(result.std)
    assert result.to_dict()["std"] is None


@pytest.mark.parametrize("angles", [[], [90.0], [-1.0, 30.0]])
def test_bad_angles_are_refused(angles):
    with pytest.raises(InputError):
        friction_from_incline(angles)
