"""Floors: validation of surface files, the overlap rule, and the friction the simulator sees."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from omni_vehicle.model import Simulator, Vehicle, inverse_kinematics
from omni_vehicle.model.surface import Region, Surface, load_surface

CONFIG = Path(__file__).resolve().parents[2] / "config"
SQUARE = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]]


def _write(tmp_path, text: str) -> Path:
    p = tmp_path / "floor.yaml"
    p.write_text(text)
    return p


@pytest.mark.parametrize("region, match", [
    ({"polygon_m": SQUARE, "friction_coefficient": 0.0}, "friction_coefficient must be"),
    ({"polygon_m": SQUARE, "friction_coefficient": float("nan")}, "friction_coefficient must"),
    ({"polygon_m": SQUARE[:2], "friction_coefficient": 0.3}, "at least 3 points"),
    ({"polygon_m": [[0, 0], [2, 2], [2, 0], [0, 2]], "friction_coefficient": 0.3},
     "must not intersect itself"),
    ({"polygon_m": [[0, 0], [1, 1], [2, 2]], "friction_coefficient": 0.3}, "zero area"),
    ({"polygon_m": SQUARE, "friction_coefficient": 0.3, "kinetic_friction_coefficient": 0.5},
     "kinetic_friction_coefficient must be"),
    ({"polygon_m": SQUARE, "friction_coefficient": 0.3, "grip": 1}, "unknown key"),
])
def test_bad_region_stops_with_one_line_naming_region_and_rule(region, match):
    with pytest.raises(ValueError, match=match) as info:
        Surface.from_dict({"regions": [region]})
    assert "regions[0]" in str(info.value) and "\n" not in str(info.value)


def test_missing_or_sectionless_file_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        load_surface(tmp_path / "nope.yaml")
    with pytest.raises(ValueError, match="no top-level 'surface'"):
        load_surface(_write(tmp_path, "floor: {}\n"))


def test_later_regions_win_where_they_overlap():
    big = Region(polygon_m=SQUARE, friction_coefficient=0.3)
    spot = Region(polygon_m=[[0.5, 0.5], [1.0, 0.5], [1.0, 1.0]], friction_coefficient=0.05,
                  kinetic_friction_coefficient=0.04)
    s = Surface((big, spot))
    assert s.friction_at(0.9, 0.6, 0.57, 0.57) == (0.05, 0.04)  # inside both: the spot
    assert s.friction_at(1.5, 1.5, 0.57, 0.57) == (0.3, 0.3)  # only the big one
    assert s.friction_at(3.0, 3.0, 0.57, 0.5) == (0.57, 0.5)  # outside: the vehicle's
    assert Surface((spot, big)).friction_at(0.9, 0.6, 0.57, 0.57) == (0.3, 0.3)


def test_shipped_wet_patch_loads_and_lies_across_the_fig14_corner():
    s = load_surface(CONFIG / "surface_wet_patch.yaml")
    assert len(s.regions) == 1
    assert s.friction_at(0.0, 3.0, 0.57, 0.57)[0] == pytest.approx(0.1)
    assert s.friction_at(3.2, 3.2, 0.57, 0.57)[0] == pytest.approx(0.57)


def test_simulator_uses_the_friction_under_each_wheel():
    veh = Vehicle.default()
    # A patch under the front pods only (contact points at x = 1.15 m).
    patch = Surface((Region(polygon_m=[[0.5, -2.0], [2.0, -2.0], [2.0, 2.0], [0.5, 2.0]],
                            friction_coefficient=0.2),))
    sim = Simulator(veh, 0.001, surface=patch)
    bd, pd = inverse_kinematics(veh, [0.2, 0.0, 0.0], np.zeros(4))
    sim.set_setpoints(bd, pd)
    out = sim.step(5)
    ratio = out.friction_limit_N / out.normal_load_N
    np.testing.assert_allclose(ratio[[0, 3]], 0.2)
    np.testing.assert_allclose(ratio[[1, 2]], veh.material.friction_coefficient)
    with pytest.raises(ValueError, match="surface must be a Surface"):
        Simulator(veh, 0.001, surface="floor.yaml")
