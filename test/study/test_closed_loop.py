"""The offline closed loop reproduces the node suite's lockstep demo, number for number."""

import math

import numpy as np
import pytest

from omni_vehicle.control.heading import EVENT_ODOM, EVENT_STALE, ScenarioHeading
from omni_vehicle.control.limiter import effective_limits
from omni_vehicle.model import Vehicle
from omni_vehicle.scenario import Scenario
from omni_vehicle.study.runner import SIZING_KEYS, LoopConfig, run_closed_loop


def _numbers(tree, prefix=""):
    """Flatten a summary mapping into {path: leaf}."""
    out = {}
    if isinstance(tree, dict):
        for k, v in tree.items():
            out.update(_numbers(v, f"{prefix}.{k}"))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            out.update(_numbers(v, f"{prefix}[{i}]"))
    else:
        out[prefix] = tree
    return out


def test_runner_summary_equals_the_lockstep_demo_summary_for_fig14(tmp_path):
    from omni_vehicle.demo import run_demo
    from omni_vehicle.report.analysis import analyse
    from omni_vehicle.report.loader import REPORT_TOPICS, load_run

    vehicle = Vehicle.default()
    scenario = Scenario.default()
    demo = run_demo(tmp_path / "demo", scenario, report=False)
    expected = analyse(load_run(demo.bag_dir, topics=REPORT_TOPICS), vehicle).summary
    got = run_closed_loop(vehicle, scenario).summary()
    want = _numbers({k: expected[k] for k in SIZING_KEYS})
    have = _numbers({k: got[k] for k in SIZING_KEYS})
    assert set(have) == set(want)
    numeric = [k for k, v in want.items() if isinstance(v, float)]
    assert len(numeric) > 140  # every motor's numbers, traction, forces, tracking
    for key, v in want.items():
        if isinstance(v, float):
            assert have[key] == pytest.approx(v, rel=1e-9, abs=1e-12), key
        else:
            assert have[key] == v, key
    assert got["motors"]["pod1_wheel"]["samples"] == expected["motors"]["pod1_wheel"]["samples"]


def test_runner_passes_simulator_options_through_and_the_model_validates_them():
    short = Scenario.from_dict({"segments": [
        {"duration_s": 0.3, "twist": [0.2, 0.0, 0.0], "blend_s": 0.1}]})
    with_tire = run_closed_loop(Vehicle.default(), short)
    without = run_closed_loop(Vehicle.default(), short, simulator={"tire_resistance": False})
    assert not np.array_equal(with_tire.tau_wheel, without.tau_wheel)
    with pytest.raises(TypeError):
        run_closed_loop(Vehicle.default(), short, simulator={"no_such_option": 1})


def test_loop_config_rejects_a_period_that_is_not_whole_steps():
    with pytest.raises(ValueError, match="whole number of dt_s steps"):
        LoopConfig(rate_hz=300.0, dt_s=0.001)
    with pytest.raises(ValueError, match="hold_s must be a number >= 0"):
        LoopConfig(hold_s=-1.0)


def test_effective_limits_take_the_motor_limit_for_zero_and_cap_larger_values():
    v = Vehicle.default()
    limits, warnings = effective_limits(
        v, max_wheel_speed_radps=0.0, max_steer_rate_radps=99.0,
        max_linear_accel_mps2=1.0, max_angular_accel_radps2=2.0)
    assert limits["max_wheel_speed_radps"] == v.pods[0].wheel_motor.speed_radps
    assert limits["max_steer_rate_radps"] == v.pods[0].steer_motor.speed_radps
    assert limits["max_angular_accel_radps2"] == 2.0
    assert len(warnings) == 1 and "max_steer_rate_radps = 99" in warnings[0]


def test_scenario_heading_uses_fresh_odom_and_falls_back_to_open_loop():
    scen = Scenario.from_dict({"segments": [
        {"duration_s": 2.0, "frame": "world", "twist": [0.3, 0.0, 0.1]}]})
    h = ScenarioHeading(scen, "auto", odom_timeout_ns=500_000_000)
    assert h.uses_odom
    assert h.heading(0.5, 0) == (pytest.approx(0.05), "")  # no odom yet: open loop, silent
    h.on_odom(0.7, 1_000_000_000)
    assert h.heading(0.5, 1_200_000_000) == (0.7, EVENT_ODOM)
    assert h.heading(0.6, 1_300_000_000) == (0.7, "")
    theta, event = h.heading(1.0, 2_000_000_000)  # 1 s old: stale
    assert event == EVENT_STALE and math.isclose(theta, 0.1)
    assert not h.on_odom(float("nan"), 2_000_000_000)
    assert not ScenarioHeading(scen, "open_loop").uses_odom
    with pytest.raises(ValueError, match="heading_source must be one of"):
        ScenarioHeading(scen, "gps")



@pytest.mark.parametrize("seed", [0, 1, 2])
def test_limiter_on_floats_is_bit_identical_to_the_array_formula(seed):
    """The per-period limiter runs on Python floats: the same bits as the (3,)-array formula."""
    from omni_vehicle.control.limiter import limit_command, ramp_twist
    from omni_vehicle.model import InverseKinematics, inverse_kinematics

    rng = np.random.default_rng(seed)
    vehicle = Vehicle.default()
    ik = InverseKinematics(vehicle)
    limits, _ = effective_limits(vehicle, max_wheel_speed_radps=0.0, max_steer_rate_radps=0.0,
                                 max_linear_accel_mps2=1.0, max_angular_accel_radps2=1.0)
    for _ in range(50):
        prev = rng.normal(scale=0.5, size=3)
        target = rng.normal(scale=0.5, size=3)
        beta = rng.uniform(-np.pi, np.pi, size=vehicle.n_pods)
        dt = float(rng.choice([0.01, 0.5]))
        # the reference: the array formula of the limiter's docstring, rule 1 then rule 2
        delta = target - prev
        dv, dw = math.hypot(delta[0], delta[1]), abs(delta[2])
        f = min(1.0, 1.0 * dt / dv if dv > dt else 1.0, 1.0 * dt / dw if dw > dt else 1.0)
        want = prev + f * delta
        for p, t in ((prev, target), (list(prev), tuple(target))):
            got, ramped = ramp_twist(p, t, dt, 1.0, 1.0)
            assert isinstance(got, np.ndarray) and got.shape == (3,)
            assert np.array_equal(got, want) and ramped == (f < 1.0)
        cmd = limit_command(ik, prev, target, beta, dt, **limits)
        bd, pd = inverse_kinematics(vehicle, want, beta)
        scale = 1.0
        if np.abs(pd).max() > limits["max_wheel_speed_radps"]:
            scale = limits["max_wheel_speed_radps"] / np.abs(pd).max()
        if np.abs(bd).max() * scale > limits["max_steer_rate_radps"]:
            scale = limits["max_steer_rate_radps"] / np.abs(bd).max()
        assert cmd.scale == scale
        if scale < 1.0:
            want_twist, bd, pd = want * scale, bd * scale, pd * scale
        else:
            want_twist = want
        assert np.array_equal(cmd.twist_body, want_twist)
        assert np.array_equal(cmd.beta_dot, bd) and np.array_equal(cmd.phi_dot, pd)
