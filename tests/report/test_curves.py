"""Curve measures of the reports: the mean level over a common range, images to reach a level."""

import pytest

from ippal.report.curves import images_to_reach, mean_level


def test_mean_level_interpolates_only_between_measured_points():
    x, y = [0, 50, 100, 150], [0.3, 0.4, 0.5, 0.51]
    # [0, 90]: trapezoids 0..50 and 50..90, the value at 90 between the points at 50 and 100 (0.48).
    assert mean_level(x, y, 0, 90) == pytest.approx(((0.3 + 0.4) / 2 * 50 + (0.4 + 0.48) / 2 * 40) / 90)
    assert mean_level(x, y, 25, 25) == pytest.approx(0.35)
    assert mean_level(x, y, 0, 150) == pytest.approx((17.5 + 22.5 + 25.25) / 150)
    with pytest.raises(ValueError, match=r"range \[0, 160\] is not inside the measured labelled images \[0, 150\]"):
        mean_level(x, y, 0, 160)  # no extrapolation
    with pytest.raises(ValueError, match="must not decrease"):
        mean_level([0, 50, 40], [0.1, 0.2, 0.3], 0, 40)


def test_images_to_reach_is_a_measured_point_never_the_start():
    assert images_to_reach([0, 40, 80], [0.3, 0.45, 0.6], 0.5) == 80.0  # not the interpolated 53.3
    assert images_to_reach([0, 40, 80], [0.6, 0.45, 0.55], 0.5) == 80.0  # the pre-trained 0.6 does not count
    assert images_to_reach([0, 40, 80], [0.3, 0.5, 0.6], 0.5) == 40.0  # at or above
    assert images_to_reach([0, 40, 80], [0.3, 0.45, 0.49], 0.5) is None
