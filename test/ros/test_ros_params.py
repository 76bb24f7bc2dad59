"""Parameters declared from validated dataclasses: descriptors, coercion, start-up errors."""

import dataclasses
from pathlib import Path

import pytest
import yaml
from rclpy.parameter import Parameter

from omni_vehicle.model import ControllerConfig
from omni_vehicle.ros.params import (
    ConfigError,
    declare_config,
    default_vehicle_file,
    derived,
    load_vehicle_param,
    parameter_table,
    ros_param,
)

REPO = Path(__file__).resolve().parents[2]


@dataclasses.dataclass(frozen=True)
class _Toy:
    """A configuration for the tests."""

    rate_hz: float = ros_param(50.0, "How often.", unit="Hz", low=1.0, high=100.0)
    gain: float = ros_param(2.0, "A writable gain.", low=0.0, read_only=False)
    name: str = ros_param("a", "A choice.", choices=("a", "b"))
    enabled: bool = ros_param(True, "A switch.")
    values_m: tuple[float, ...] = ros_param((), "Some lengths.", unit="m")

    def __post_init__(self):
        if self.gain > 10.0 * self.rate_hz:
            raise ValueError(f"gain must be <= 10 rate_hz, got {self.gain!r}")


def _node(ros_context, overrides=()):
    import rclpy

    return rclpy.create_node(
        "toy",
        context=ros_context,
        parameter_overrides=[Parameter(k, value=v) for k, v in overrides],
    )


def test_every_field_becomes_a_described_parameter(ros_context):
    node = _node(ros_context)
    config = declare_config(node, _Toy)
    assert config == _Toy()
    desc = node.describe_parameter("rate_hz")
    assert desc.description.startswith("[Hz] How often.")
    assert desc.read_only
    assert (desc.floating_point_range[0].from_value, desc.floating_point_range[0].to_value) == (
        1.0,
        100.0,
    )
    assert not node.describe_parameter("gain").read_only
    assert "one of: a, b" in node.describe_parameter("name").additional_constraints
    node.destroy_node()


def test_integers_are_accepted_for_floats(ros_context):
    node = _node(ros_context, [("rate_hz", 20), ("values_m", [1, 2])])
    config = declare_config(node, _Toy)
    assert config.rate_hz == 20.0 and isinstance(config.rate_hz, float)
    assert config.values_m == (1.0, 2.0)
    node.destroy_node()


@pytest.mark.parametrize(
    "overrides, match",
    [
        ([("rate_hz", 1000.0)], "rate_hz.*How often"),
        ([("rate_hz", "fast")], "'rate_hz' = 'fast' must be a number"),
        ([("name", "c")], "'name' = 'c' must be one of a, b"),
        ([("enabled", 3)], "'enabled'.*wrong type"),
        ([("gain", 900.0)], "gain must be <= 10 rate_hz"),
    ],
)
def test_invalid_parameters_fail_at_start_up_saying_what_to_fix(ros_context, overrides, match):
    node = _node(ros_context, overrides)
    with pytest.raises(ConfigError, match=match) as info:
        declare_config(node, _Toy)
    assert "Fix it" in str(info.value) or "How often" in str(info.value)
    node.destroy_node()


def test_run_time_changes_are_validated_by_the_dataclass(ros_context):
    node = _node(ros_context)
    seen = []
    declare_config(node, _Toy, on_change=seen.append)
    result = node.set_parameters([Parameter("gain", value=5000.0)])[0]
    assert not result.successful and "gain must be" in result.reason
    assert node.set_parameters([Parameter("gain", value=3.0)])[0].successful
    assert seen and seen[-1].gain == 3.0
    assert not node.set_parameters([Parameter("rate_hz", value=10.0)])[0].successful  # read-only
    node.destroy_node()


def test_model_dataclass_gets_descriptions_from_its_docstring(ros_context):
    node = _node(ros_context, [("controller.wheel_kp_Nms_per_rad", 1000)])
    config = declare_config(node, ControllerConfig, prefix="controller")
    assert config.wheel_kp_Nms_per_rad == 1000.0
    desc = node.describe_parameter("controller.anti_windup_per_s").description
    assert desc.startswith("[1/s]") and "Back-calculation" in desc
    rows = parameter_table(ControllerConfig, "controller")
    assert {r["name"] for r in rows} >= {"controller.steer_kp_Nms_per_rad"}
    node.destroy_node()


def test_default_vehicle_file_is_shipped_and_loads():
    path = default_vehicle_file()
    assert path.is_file()
    assert load_vehicle_param("").n_pods == 4


def test_missing_vehicle_file_says_what_to_give(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        load_vehicle_param(str(tmp_path / "nope.yaml"))
    bad = tmp_path / "bad.yaml"
    bad.write_text("vehicle:\n  chassis_mass_kg: -1.0\n")
    with pytest.raises(ConfigError, match="chassis_mass_kg"):
        load_vehicle_param(str(bad))


@pytest.mark.parametrize("name", ["kinematics", "plant"])
def test_shipped_params_files_load_into_the_dataclasses(ros_context, name):
    from omni_vehicle.nodes.kinematics import KinematicsConfig, KinematicsNode
    from omni_vehicle.nodes.plant import PlantConfig, PlantNode

    path = REPO / "config" / f"{name}.yaml"
    params = yaml.safe_load(path.read_text())["/**"]["ros__parameters"]
    cls, config_cls = {
        "kinematics": (KinematicsNode, KinematicsConfig),
        "plant": (PlantNode, PlantConfig),
    }[name]
    fields = {f.name for f in dataclasses.fields(config_cls)}
    assert fields <= set(params), f"{path} misses {fields - set(params)}"
    node = cls(context=ros_context, cli_args=["--ros-args", "--params-file", str(path)])
    assert node.config == config_cls(
        **{k: (tuple(v) if isinstance(v, list) else v) for k, v in params.items() if k in fields}
    )
    node.destroy_node()


def _vehicle_params_file(tmp_path, **changes):
    doc = yaml.safe_load((REPO / "config" / "navy_vehicle.yaml").read_text())
    doc["/**"]["ros__parameters"]["vehicle"].update(changes)
    path = tmp_path / "vehicle_params.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_vehicle_given_as_parameters_file_is_simulated(ros_context, tmp_path):
    from omni_vehicle.nodes.plant import PlantNode

    path = _vehicle_params_file(tmp_path, payload_mass_kg=1000.0)
    node = PlantNode(
        context=ros_context,
        cli_args=["--ros-args", "--params-file", str(path), "-p", "real_time_factor:=0.0"],
    )
    assert node.vehicle.payload_mass_kg == 1000.0
    assert node.get_parameter("vehicle.payload_mass_kg").value == 1000.0
    node.destroy_node()


def test_broken_vehicle_in_parameters_file_fails_at_start_up(ros_context, tmp_path):
    from omni_vehicle.nodes.kinematics import KinematicsNode

    path = _vehicle_params_file(tmp_path, chassis_mass_kg=-1.0)
    with pytest.raises(ConfigError, match="chassis_mass_kg"):
        KinematicsNode(context=ros_context, cli_args=["--ros-args", "--params-file", str(path)])


def test_the_vehicle_file_is_found_by_the_one_rule_of_shipped_config_files(tmp_path):
    from omni_vehicle.config_files import (
        default_scenario_path,
        shipped_config_file,
        shipped_or_given,
    )

    assert default_vehicle_file() == shipped_config_file("navy_vehicle.yaml")
    assert default_scenario_path() == shipped_config_file("maneuver_fig14.yaml")
    floor = "surface_wet_patch.yaml"
    assert shipped_or_given(floor) == shipped_config_file(floor)
    assert shipped_config_file("no_such_file.yaml") is None
    given = tmp_path / "navy_vehicle.yaml"
    given.write_text("vehicle: {}\n")
    assert shipped_or_given(given) == given  # a file that exists is taken as given


@dataclasses.dataclass(frozen=True)
class _Lists:
    """String lists and a derived field (not a parameter)."""

    topics: tuple[str, ...] = ros_param((), "Some topics.")
    exclude: tuple[str, ...] = ros_param(("/rosout",), "Topics never taken.")
    mode: str = derived("unset")


def test_string_lists_are_declared_and_derived_fields_are_not_parameters(ros_context):
    node = _node(ros_context, [("topics", ["/a", "b"])])
    config = declare_config(node, _Lists)
    assert config == _Lists(topics=("/a", "b"), exclude=("/rosout",), mode="unset")
    assert node.get_parameter("exclude").value == ["/rosout"]
    assert not node.has_parameter("mode")
    assert [r["name"] for r in parameter_table(_Lists)] == ["topics", "exclude"]
    node.destroy_node()


def test_an_empty_string_list_default_keeps_its_type(ros_context):
    node = _node(ros_context)
    assert declare_config(node, _Lists).topics == ()
    node.destroy_node()


def test_the_dataclass_rule_leads_the_start_up_error(ros_context):
    node = _node(ros_context, [("gain", 900.0), ("rate_hz", 2.0)])
    with pytest.raises(ConfigError, match=r"^gain must be <= 10 rate_hz, got 900.0\. Fix it"):
        declare_config(node, _Toy)
    node.destroy_node()


def test_check_finite_ranges_names_the_first_field_out_of_range():
    from omni_vehicle.ros.params import check_finite_ranges

    @dataclasses.dataclass(frozen=True)
    class Rates:
        rate_hz: float = 1.0
        timeout_s: float = 0.0

    check_finite_ranges(Rates(), positive=("rate_hz",), non_negative=("timeout_s",))
    with pytest.raises(ValueError, match=r"^rate_hz must be > 0, got 0\.0$"):
        check_finite_ranges(Rates(rate_hz=0.0), positive=("rate_hz",))
    with pytest.raises(ValueError, match=r"^rate_hz must be > 0, got nan$"):
        check_finite_ranges(Rates(rate_hz=float("nan")), positive=("rate_hz",))
    with pytest.raises(ValueError, match=r"^timeout_s must be >= 0, got -1\.0$"):
        check_finite_ranges(Rates(timeout_s=-1.0), non_negative=("timeout_s",))
    with pytest.raises(ValueError, match=r"^timeout_s must be >= 0, got inf$"):
        check_finite_ranges(Rates(timeout_s=float("inf")), non_negative=("timeout_s",))
