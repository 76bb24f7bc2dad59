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
    """The compiled limiter (``control.kernels``) gives the same bits as the (3,)-array formula."""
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


def _per_tick_reference(vehicle, scenario, loop):
    """The closed loop written out with the per-tick Python API the nodes call (the sequence of
    the runner's docstring): maneuver tick, kinematics tick, ``Simulator.step``."""
    from omni_vehicle.control.heading import scenario_command
    from omni_vehicle.control.kernels import odom_yaw
    from omni_vehicle.control.limiter import limit_command
    from omni_vehicle.model import InverseKinematics, Simulator
    from omni_vehicle.study.runner import RECORDED_FIELDS

    sim = Simulator(vehicle, dt_s=loop.dt_s)
    ik = InverseKinematics(vehicle)
    limits, _ = effective_limits(
        vehicle, max_wheel_speed_radps=loop.max_wheel_speed_radps,
        max_steer_rate_radps=loop.max_steer_rate_radps,
        max_linear_accel_mps2=loop.max_linear_accel_mps2,
        max_angular_accel_radps2=loop.max_angular_accel_radps2)
    headings = ScenarioHeading(scenario, loop.heading_source, int(loop.odom_timeout_s * 1e9))
    steps = loop.steps_per_period
    period_ns = steps * int(round(loop.dt_s * 1e9))
    zeros = np.zeros(vehicle.n_pods)
    sim.set_setpoints(zeros, zeros)
    previous, target = np.zeros(3), (0.0, 0.0, 0.0)
    rec = {k: [] for k in ("beta", "phi", "u", "pose", "table", "cmd", "lim")}
    t_ns = 0
    while True:
        out = sim.step(steps)
        t_ns += period_ns
        state = sim.state
        yaw = odom_yaw(float(state.pose_world[2]))
        rec["beta"].append(state.beta)
        rec["phi"].append(state.phi)
        rec["u"].append(state.u)
        rec["pose"].append([state.pose_world[0], state.pose_world[1], yaw])
        rec["table"].append(out.table(RECORDED_FIELDS))
        headings.on_odom(yaw, t_ns)
        if t_ns == period_ns:
            headings.start()
        t_s = (t_ns - period_ns) * 1e-9
        cmd = (0.0, 0.0, 0.0)
        if 0.0 <= t_s < scenario.duration_s:
            theta, _ = headings.heading(t_s, t_ns)
            cmd = scenario_command(scenario, t_s, theta)
        rec["cmd"].append(cmd)
        lim = limit_command(ik, previous, target, state.beta, 1.0 / loop.rate_hz, **limits)
        target, previous = cmd, lim.twist_body
        rec["lim"].append(previous)
        if t_s >= scenario.duration_s + loop.hold_s:
            return {k: np.array(v, dtype=float) for k, v in rec.items()}
        sim.set_setpoints(lim.beta_dot, lim.phi_dot)


@pytest.mark.parametrize("heading_source", ["auto", "open_loop"])
def test_compiled_loop_is_the_per_tick_api_bit_for_bit(heading_source):
    """The compiled closed loop runs the nodes' per-tick kernels in the documented order: every
    recorded series equals the same loop written with the Python API, bit for bit (a world-frame
    manoeuvre with blends, rotation and a joint-limited swing of the pods)."""
    vehicle = Vehicle.default()
    scenario = Scenario.from_dict({"blend_shape": "cosine", "segments": [
        {"duration_s": 1.0, "frame": "world", "twist": [0.3, 0.2, 0.0], "blend_s": 0.5},
        {"duration_s": 1.0, "frame": "world", "twist": [0.0, 0.4, 0.3], "blend_s": 0.4},
        {"duration_s": 0.6, "twist": [-0.4, 0.0, 0.0]}]})
    loop = LoopConfig(heading_source=heading_source, max_linear_accel_mps2=5.0,
                      max_steer_rate_radps=0.5)
    got = run_closed_loop(vehicle, scenario, loop=loop)
    want = _per_tick_reference(vehicle, scenario, loop)
    nf = got.traction.shape[2]
    assert want["beta"].shape[0] == got.beta.shape[0] == 311  # (2.6 s + 0.5 s hold) x 100 Hz + 1
    np.testing.assert_array_equal(got.beta, want["beta"])
    np.testing.assert_array_equal(got.phi, want["phi"])
    np.testing.assert_array_equal(got.u, want["u"])
    np.testing.assert_array_equal(got.pose_world, want["pose"])
    np.testing.assert_array_equal(got.traction, want["table"][:, :, :nf])
    np.testing.assert_array_equal(got.tau_steer, want["table"][:, :, nf])
    np.testing.assert_array_equal(got.tau_wheel, want["table"][:, :, nf + 1])
    np.testing.assert_array_equal(got.cmd_twist, want["cmd"])
    np.testing.assert_array_equal(got.limited_twist, want["lim"])
    assert np.abs(got.limited_twist).max() > 0.05  # the vehicle moved
    assert np.abs(got.cmd_twist - got.limited_twist).max() > 0.01  # and the limiter acted


def test_compiled_loop_raises_the_models_error_when_it_diverges():
    """A non-finite state stops the compiled loop with the model's FloatingPointError, as
    ``Simulator.step`` does (the model's own divergence case: a 1e150 twist at 0.1 s steps)."""
    short = Scenario.from_dict({"segments": [{"duration_s": 0.5, "twist": [0.3, 0.0, 0.0]}]})
    with pytest.raises(FloatingPointError, match="non-finite"):
        run_closed_loop(Vehicle.default(), short, loop=LoopConfig(rate_hz=10.0, dt_s=0.1),
                        simulator={"initial_twist_body": (1e150, 0.0, 1e150)})
