"""Vehicle parameters: defaults, validation messages, YAML loading."""

from __future__ import annotations

import dataclasses
import pathlib
import subprocess
import sys
import textwrap

import pytest

from omni_vehicle.model import MotorLimits, Pod, Tire, TireMaterial, Vehicle, load_vehicle

ROOT = pathlib.Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config" / "navy_vehicle.yaml"


def test_default_vehicle_matches_errata():
    v = Vehicle.default()
    assert v.n_pods == 4
    assert v.total_mass_kg == pytest.approx(6803.9, abs=0.05)
    assert v.chassis_mass_kg + v.payload_mass_kg == pytest.approx(6350.3, abs=0.05)
    assert v.chassis_yaw_inertia_kgm2 + v.payload_yaw_inertia_kgm2 == pytest.approx(4238.8,
                                                                                     abs=0.05)
    assert [p.position_m for p in v.pods] == [(1.0, 0.6), (-1.0, 0.6), (-1.0, -0.6), (1.0, -0.6)]
    p = v.pods[0]
    assert (p.offset_m, p.wheel_radius_m) == (0.15, 0.2032)
    assert p.mass_kg == pytest.approx(113.4, abs=0.01)
    assert p.com_offset_m == p.offset_m  # CoM at the wheel centre
    assert (p.tire.outer_radius_m, p.tire.inner_radius_m, p.tire.width_m) == (0.2032, 0.1651,
                                                                              0.127)
    assert v.material == TireMaterial(63.43e6, 0.48, 0.092, 0.57)
    assert v.rolling_coefficient == "derived"
    assert v.rolling_coefficient_value == pytest.approx(2 ** (-5 / 3))


def test_shipped_config_loads_and_equals_default():
    assert load_vehicle(CONFIG) == Vehicle.default()


def test_shipped_config_is_a_ros_params_file():
    import yaml

    doc = yaml.safe_load(CONFIG.read_text())
    assert list(doc) == ["/**"]
    assert "vehicle" in doc["/**"]["ros__parameters"]

    # Every leaf is a scalar or a list of scalars of one type (a valid ROS 2 parameter).
    def leaves(d, path=""):
        for k, v in d.items():
            if isinstance(v, dict):
                yield from leaves(v, f"{path}.{k}")
            else:
                yield f"{path}.{k}", v

    for name, value in leaves(doc["/**"]["ros__parameters"]):
        if isinstance(value, list):
            assert len({type(x) for x in value}) == 1, name
            assert all(isinstance(x, (int, float, str, bool)) for x in value), name
        else:
            assert isinstance(value, (int, float, str, bool)), name


def test_round_trip_through_dict():
    v = Vehicle.default().replace(payload_com_m=(0.2, -0.1), rolling_coefficient="printed")
    assert Vehicle.from_dict(v.to_dict()) == v


def test_configure_fails_with_fewer_than_three_pods():
    with pytest.raises(ValueError, match=r"at least 3 pods.*got 2"):
        Vehicle(pods=(Pod(position_m=(1.0, 0.0)), Pod(position_m=(-1.0, 0.0))))


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ({"offset_m": -0.1}, r"pods\[2\]\.offset_m must be > 0, got -0\.1"),
        ({"wheel_radius_m": 0.0}, r"pods\[2\]\.wheel_radius_m must be > 0, got 0"),
        ({"mass_kg": float("nan")}, r"pods\[2\]\.mass_kg must be finite"),
        ({"position_m": (0.0, 0.0)}, r"pods\[2\]\.position_m must not be at the origin"),
        ({"tire": {"inner_radius_m": 0.3}}, r"pods\[2\]\.tire\.inner_radius_m must be < "),
        ({"wheel_motor": {"torque_Nm": -5.0}}, r"pods\[2\]\.wheel_motor\.torque_Nm must be > 0"),
        ({"ofset_m": 0.1}, r"pods\[2\]: unknown key\(s\) ofset_m"),
    ],
)
def test_invalid_pod_field_is_named(override, message):
    d = Vehicle.default().to_dict()
    pod = d["pods"][2]
    for k, v in override.items():
        if isinstance(v, dict):
            pod[k].update(v)
        else:
            pod[k] = v
    with pytest.raises(ValueError, match=message):
        Vehicle.from_dict(d)


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ({"chassis_mass_kg": 0.0}, r"vehicle\.chassis_mass_kg must be > 0, got 0"),
        ({"rolling_coefficient": "magic"}, r"rolling_coefficient must be one of"),
        ({"material": {"poisson_ratio": 0.7}}, r"material\.poisson_ratio must be in \[0, 0\.5\)"),
        ({"gravity": 9.8}, r"unknown key\(s\) gravity"),
        ({"payload_com_m": [0.0]}, r"payload_com_m must be a pair"),
    ],
)
def test_invalid_vehicle_field_is_named(override, message):
    d = Vehicle.default().to_dict()
    for k, v in override.items():
        if isinstance(v, dict):
            d[k].update(v)
        else:
            d[k] = v
    with pytest.raises(ValueError, match=message):
        Vehicle.from_dict(d)


def test_collinear_pods_rejected():
    pods = tuple(Pod(position_m=(x, 0.5)) for x in (-1.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="collinear"):
        Vehicle(pods=pods)


def test_yaml_errors_name_the_key(tmp_path):
    text = CONFIG.read_text().replace("pod2: {position_m: [-1.0, 0.6]}",
                                      "pod2: {position_m: [-1.0, 0.6], offset_m: -0.1}")
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    with pytest.raises(ValueError, match=r"vehicle\.pods\.pod2\.offset_m must be > 0, got -0\.1"):
        load_vehicle(bad)
    bad.write_text(CONFIG.read_text().replace("hysteresis:", "hysteresys:"))
    with pytest.raises(ValueError, match=r"vehicle\.material: unknown key\(s\) hysteresys"):
        load_vehicle(bad)
    bad.write_text(CONFIG.read_text().replace("pod4:", "pod5:"))
    with pytest.raises(ValueError, match="without gaps"):
        load_vehicle(bad)
    bad.write_text("other: {}\n")
    with pytest.raises(ValueError, match="no 'vehicle' section"):
        load_vehicle(bad)


def test_plain_vehicle_section_and_per_pod_override(tmp_path):
    f = tmp_path / "v.yaml"
    f.write_text(textwrap.dedent("""
        vehicle:
          payload_mass_kg: 0.0
          pods:
            defaults: {offset_m: 0.2, wheel_motor: {torque_Nm: 800.0}}
            pod1: {position_m: [1.0, 0.0]}
            pod2: {position_m: [-0.5, 0.8], wheel_motor: {speed_radps: 3.0}}
            pod3: {position_m: [-0.5, -0.8], offset_m: 0.1}
    """))
    v = load_vehicle(f)
    assert v.n_pods == 3
    assert [p.offset_m for p in v.pods] == [0.2, 0.2, 0.1]
    assert v.pods[1].wheel_motor == MotorLimits(800.0, 3.0, 2500.0)
    assert v.pods[0].wheel_motor.torque_Nm == 800.0
    assert v.payload_mass_kg == 0.0


def test_dataclasses_are_frozen():
    v = Vehicle.default()
    with pytest.raises(dataclasses.FrozenInstanceError):
        v.chassis_mass_kg = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="inner_radius_m must be <"):
        Tire(outer_radius_m=0.1, inner_radius_m=0.2)


def test_model_never_imports_rclpy():
    code = ("import sys, omni_vehicle.model as m; m.Simulator(m.Vehicle.default()).step(); "
            "assert 'rclpy' not in sys.modules, 'rclpy imported'")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT, timeout=600)
