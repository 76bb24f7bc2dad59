"""Plant node: integrate the vehicle in real time or faster; joint states, odometry, traction.

A thin shell over :class:`omni_vehicle.model.Simulator`. Time advances in **control periods** of
``1 / publish_rate_hz`` of simulated time, each a whole number of fixed ``dt_s`` steps; at the
end of every period the node publishes, in this order,

- ``joint_states`` (sensor_msgs/JointState): ``pod<i>_steer`` position beta wrapped to
  (-pi, pi], ``pod<i>_wheel`` position phi unwrapped, velocities, effort = motor torque (N m);
- ``odom`` (nav_msgs/Odometry): pose of ``base_frame_id`` in ``odom_frame_id``, twist in
  ``base_frame_id`` axes; the covariance is a 1e-9 diagonal (ground truth of a planar model);
- ``traction`` (std_msgs/Float64MultiArray, dims ``[pod, field]``, columns
  :data:`omni_vehicle.interfaces.TRACTION_FIELDS`);
- ``/clock`` (rosgraph_msgs/Clock) when ``publish_clock:=true``.

``odom``, ``traction`` and ``/diagnostics`` are built only while someone subscribes to them (the
publisher's matched-subscription count, checked every period): building messages nobody reads
is most of a period's cost as fast as possible. ``joint_states`` and ``/clock`` always go out.

``/diagnostics`` (at ``diagnostics_rate_hz`` of simulated time) carries one status per pod,
``omni_vehicle/pod<i>/traction`` (OK below 0.8 utilisation, WARN from 0.8, ERROR "slip predicted"
from 1.0; the values are those of the worst period since the last report), and the vehicle
status ``omni_vehicle/vehicle`` (constraint residual, measured real-time factor, step overruns,
lost time, setpoint age, rejected messages).

Inputs: ``pod_setpoints`` (JointState velocities, by joint name) in ``control_mode:=velocity``,
``pod_torques`` (JointState efforts) in ``control_mode:=torque``, ``external_wrench``
(WrenchStamped, force at O and moment about z; ``header.frame_id`` = ``base_frame_id`` or '' for
body axes, ``odom_frame_id`` for world axes; held until the next message). Service ``~/reset``
(std_srvs/Trigger): the vehicle back to its initial pose, steering angles and rest, wrench
cleared; the clock keeps running forward (no backward time jump for ``use_sim_time`` nodes).

Pacing (``real_time_factor``):

- ``> 0``: a steady-clock timer fires every period / real_time_factor of wall time; each call
  advances as many whole periods as the wall clock says are due (no drift: one period per
  point of the timer's grid, counted from its start, not from the previous call). A call that
  had to catch up more than one period (it came a whole timer period late) counts as a step
  overrun; a backlog beyond ``max_catch_up_s`` is dropped and
  reported as ``lost_time_s`` (ERROR), never silently.
- ``0``: as fast as possible, one period per executor callback, so other nodes in the same
  executor run between periods. Once a controller answers every period (``pod_setpoints``
  stamped with the current sim time: a kinematics node with ``use_sim_time:=true``), the plant
  steps as soon as the answer arrives and waits at most ``fast_sync_timeout_s`` of wall time for
  it, so the controller keeps up in any executor; after three missed answers it free-runs again.

``lockstep:=true`` (needs ``publish_clock:=true``): after the first period (run on zero
setpoints, since a sim-time timer cannot fire at t = 0), the plant advances a period only after
it has received the ``pod_setpoints`` stamped with the current sim time whose steering positions
equal the beta it published at that time (a message without positions is matched on its stamp
alone). The kinematics node recomputes a period when beta(t) arrives after its tick, so the
setpoints for time t always see beta(t): two runs of the same scenario give identical joint
states whatever the CPU load. Set the kinematics ``rate_hz`` equal to ``publish_rate_hz``.

Safe reactions: no setpoints for ``setpoint_timeout_s`` of sim time (or none yet) -> the motors
brake to zero speed and a WARN says so; bad messages (wrong names, lengths, NaN, unknown frame)
are rejected with a throttled warning naming the problem; a diverging model step is reported and
the vehicle brakes. Invalid parameters fail at start-up with a message saying what to fix.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from omni_vehicle.interfaces import TRACTION_FIELDS, TRACTION_ROW_FIELDS, VEHICLE_STATUS_NAME
from omni_vehicle.ros.conversions import (
    ERROR,
    OK,
    WARN,
    JointLayout,
    MessageError,
    diagnostic_array,
    diagnostic_status,
    joint_order,
    joint_state_template,
    ns_to_stamp,
    odometry_blocks,
    odometry_msg,
    odometry_template,
    stamp_to_ns,
    traction_msg,
    wrench_to_array,
)
from omni_vehicle.ros.diagnostics import ThrottledWarnings, traction_statuses
from omni_vehicle.ros.params import ConfigError, declare_config, load_node_vehicle, ros_param
from omni_vehicle.ros.runner import run_node
from omni_vehicle.ros.viz import VizPublisher
from omni_vehicle.scenario import shipped_or_given

_UTILIZATION = TRACTION_FIELDS.index("traction_utilization")
_SLIDING = TRACTION_ROW_FIELDS.index("sliding")


@dataclasses.dataclass(frozen=True)
class PlantConfig:
    """Parameters of the plant node (one ROS parameter per field)."""

    vehicle_file: str = ros_param(
        "",
        "Vehicle YAML (a `vehicle` section); '' = the shipped navy_vehicle.yaml. It must be the "
        "kinematics node's vehicle too, or the wheels fight.",
    )
    contact_model: str = ros_param(
        "friction",
        "friction: each pod sticks while its ground force stays inside mu F_z and slides "
        "otherwise (wheel slip, odometry drift); no_slip: the paper's idealisation, the wheels "
        "never slide whatever the floor (traction diagnostics then only predict slip).",
        choices=("friction", "no_slip"),
    )
    surface_file: str = ros_param(
        "",
        "Floor YAML (a `surface` section: world-frame polygons with their own mu, e.g. the "
        "shipped surface_wet_patch.yaml); '' = the vehicle's tread friction everywhere. A "
        "bad file stops the node with a line saying what to fix.",
    )
    dt_s: float = ros_param(
        0.001,
        "Fixed integration step. Larger is cheaper but less accurate; too large makes the PI "
        "loops and tire model unstable (the model reports divergence).",
        unit="s",
        low=1e-5,
        high=0.05,
    )
    publish_rate_hz: float = ros_param(
        100.0,
        "Control period rate: outputs are published and commands applied every "
        "1/publish_rate_hz of sim time, which must be a whole number of dt_s steps.",
        unit="Hz",
        low=0.1,
        high=1000.0,
    )
    real_time_factor: float = ros_param(
        1.0,
        "Sim seconds per wall second: 1 real time, 10 ten times faster, 0 as fast as "
        "possible. Faster than the CPU allows shows up as step overruns and lost time.",
        low=0.0,
        high=10000.0,
    )
    publish_clock: bool = ros_param(
        False,
        "Publish /clock from the simulation (stamps then use sim time): run the other nodes "
        "with use_sim_time:=true. Needed for real_time_factor != 1 and for lockstep.",
    )
    lockstep: bool = ros_param(
        False,
        "Advance a control period only after the pod_setpoints for the current sim time "
        "arrived: deterministic as-fast-as-possible runs. Needs publish_clock:=true; without a "
        "controller publishing setpoints the simulation waits forever.",
    )
    control_mode: str = ros_param(
        "velocity",
        "velocity: pod_setpoints drive the PI velocity loops; torque: pod_torques (efforts) "
        "drive the motors directly, bypassing the controllers.",
        choices=("velocity", "torque"),
    )
    setpoint_timeout_s: float = ros_param(
        0.5,
        "Sim time without a valid command after which the motors brake to zero speed (WARN); "
        "0 disables (a dead controller leaves the vehicle driving).",
        unit="s",
        low=0.0,
        high=3600.0,
        read_only=False,
    )
    odom_frame_id: str = ros_param("odom", "World frame of odom (header.frame_id, REP 105).")
    base_frame_id: str = ros_param(
        "base_link", "Body frame: odom child_frame_id; external_wrench in body axes."
    )
    initial_x_m: float = ros_param(0.0, "Initial X of the body origin in odom.", unit="m")
    initial_y_m: float = ros_param(0.0, "Initial Y of the body origin in odom.", unit="m")
    initial_yaw_rad: float = ros_param(0.0, "Initial heading theta in odom.", unit="rad")
    initial_beta_rad: tuple[float, ...] = ros_param(
        (),
        "Initial steering angle of each pod (N values, from the radial direction, CCW); "
        "empty = all 0 (wheels radial).",
        unit="rad",
    )
    diagnostics_rate_hz: float = ros_param(
        10.0,
        "Rate of /diagnostics in sim time (traction statuses report the worst period since "
        "the last report). High rates cost CPU at fast real-time factors.",
        unit="Hz",
        low=0.01,
        high=1000.0,
    )
    fast_sync_timeout_s: float = ros_param(
        0.05,
        "real_time_factor 0 without lockstep: once a controller answers every period "
        "(pod_setpoints stamped with the current sim time), wait at most this long (wall "
        "time) for its answer before stepping on, so it keeps up in any executor; after 3 "
        "missed answers the plant free-runs again. 0 = never wait (the controller may lag).",
        unit="s",
        low=0.0,
        high=10.0,
    )
    max_catch_up_s: float = ros_param(
        1.0,
        "Largest backlog behind the wall clock that is caught up; beyond it the excess is "
        "dropped and counted as lost_time_s (ERROR). Only with real_time_factor > 0.",
        unit="s",
        low=0.0,
        high=60.0,
    )
    thread_priority: int = ros_param(
        50,
        "Plant process with real_time_factor > 0: SCHED_FIFO priority asked for its threads "
        "(as ros2_control's controller_manager does), so a busy machine cannot delay its "
        "periods; without the permission (CAP_SYS_NICE, rtprio in limits.conf) a WARN says so "
        "and it runs at normal priority. 0 = never ask. Not used as fast as possible.",
        low=0,
        high=99,
    )
    markers_rate_hz: float = ros_param(
        10.0,
        "Rate of the markers scene (MarkerArray) in sim time, built only while subscribed; at "
        "most one per control period. High rates cost CPU at fast real-time factors.",
        unit="Hz",
        low=0.01,
        high=1000.0,
    )
    publish_tf: bool = ros_param(
        True,
        "Publish /tf (odom -> base_link -> pod<i> -> wheel<i>) and /tf_static where tf2_msgs is "
        "installed (a full ROS 2 install); without it nothing is published and an INFO says so.",
    )

    def __post_init__(self):
        for name in ("dt_s", "publish_rate_hz", "diagnostics_rate_hz", "markers_rate_hz"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0.0:
                raise ValueError(f"{name} must be > 0, got {value!r}")
        for name in (
            "real_time_factor",
            "setpoint_timeout_s",
            "max_catch_up_s",
            "fast_sync_timeout_s",
        ):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0.0:
                raise ValueError(f"{name} must be >= 0, got {value!r}")
        dt_ns = self.dt_s * 1e9
        if abs(dt_ns - round(dt_ns)) > 1e-6 * dt_ns:
            raise ValueError(f"dt_s must be a whole number of nanoseconds, got {self.dt_s!r}")
        steps = 1.0 / (self.publish_rate_hz * self.dt_s)
        if round(steps) < 1 or abs(steps - round(steps)) > 1e-6 * steps:
            raise ValueError(
                f"the control period 1/publish_rate_hz = {1.0 / self.publish_rate_hz:g} s must be "
                f"a whole number of dt_s = {self.dt_s:g} s steps (e.g. publish_rate_hz 100 with "
                "dt_s 0.001)"
            )
        if self.lockstep and not self.publish_clock:
            raise ValueError(
                "lockstep:=true needs publish_clock:=true (the kinematics node, with "
                "use_sim_time:=true, stamps its setpoints with the plant's clock)"
            )
        if not all(math.isfinite(b) for b in self.initial_beta_rad):
            raise ValueError(f"initial_beta_rad must be finite, got {self.initial_beta_rad!r}")
        for name in ("initial_x_m", "initial_y_m", "initial_yaw_rad"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be finite, got {getattr(self, name)!r}")
        if (
            not self.odom_frame_id
            or not self.base_frame_id
            or (self.odom_frame_id == self.base_frame_id)
        ):
            raise ValueError(
                "odom_frame_id and base_frame_id must be two different non-empty frame ids, "
                f"got {self.odom_frame_id!r} and {self.base_frame_id!r}"
            )

    @property
    def steps_per_period(self) -> int:
        """Fixed steps per control period."""
        return int(round(1.0 / (self.publish_rate_hz * self.dt_s)))

    @property
    def dt_ns(self) -> int:
        """The step in integer nanoseconds (sim time is kept as an integer count)."""
        return int(round(self.dt_s * 1e9))


@dataclasses.dataclass(frozen=True)
class MotorOverrides:
    """Motor limits applied to every pod, overriding the vehicle file (0 = keep the file's)."""

    torque_Nm: float = ros_param(
        0.0,
        "Peak motor torque at the joint; 0 = the vehicle file's. Too high breaks traction.",
        unit="N m",
        low=0.0,
    )
    speed_radps: float = ros_param(
        0.0,
        "Maximum joint speed (setpoints are clamped to it); 0 = the vehicle file's.",
        unit="rad/s",
        low=0.0,
    )
    power_W: float = ros_param(
        0.0, "Maximum mechanical motor power; 0 = the vehicle file's.", unit="W", low=0.0
    )

    def __post_init__(self):
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not math.isfinite(value) or value < 0.0:
                raise ValueError(f"{f.name} must be >= 0 (0 = vehicle file), got {value!r}")

    def apply(self, limits):
        """``limits`` (a model ``MotorLimits``) with the non-zero fields replaced."""
        changes = {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if getattr(self, f.name) > 0.0
        }
        return dataclasses.replace(limits, **changes) if changes else limits


def _with_motor_overrides(vehicle, steer: MotorOverrides, wheel: MotorOverrides):
    pods = tuple(
        dataclasses.replace(
            pod, steer_motor=steer.apply(pod.steer_motor), wheel_motor=wheel.apply(pod.wheel_motor)
        )
        for pod in vehicle.pods
    )
    return dataclasses.replace(vehicle, pods=pods)


class PlantNode(Node):
    """The vehicle simulator as a ROS node (see the module docstring).

    Parameters
    ----------
    node_name : str
        Node name (default ``plant``).
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``namespace``, ``cli_args``,
        ``parameter_overrides``, ...).

    Raises
    ------
    ConfigError
        Invalid parameters or vehicle file (the message says what to fix).
    """

    def __init__(self, node_name: str = "plant", **kwargs):
        super().__init__(node_name, **kwargs)
        try:
            self._setup()
        except ConfigError:
            self.destroy_node()
            raise

    # ---------------------------------------------------------------------------- set-up
    def _setup(self) -> None:
        from omni_vehicle.model import ControllerConfig, Simulator

        cfg = declare_config(self, PlantConfig, on_change=self._on_config)
        controller = declare_config(self, ControllerConfig, prefix="controller")
        steer = declare_config(self, MotorOverrides, prefix="steer_motor")
        wheel = declare_config(self, MotorOverrides, prefix="wheel_motor")
        vehicle = load_node_vehicle(self, cfg.vehicle_file)
        try:
            vehicle = _with_motor_overrides(vehicle, steer, wheel)
        except ValueError as exc:
            raise ConfigError(f"invalid steer_motor/wheel_motor parameters: {exc}") from None
        n = vehicle.n_pods
        if cfg.initial_beta_rad and len(cfg.initial_beta_rad) != n:
            raise ConfigError(
                f"parameter 'initial_beta_rad' has {len(cfg.initial_beta_rad)} values but the "
                f"vehicle has {n} pods: give {n} angles in rad, or [] for all zero"
            )
        from omni_vehicle.model import _warmup

        notice = _warmup.compile_notice()
        if notice:
            self.get_logger().info(notice)
        surface = None
        if cfg.surface_file:
            from omni_vehicle.model import load_surface

            try:
                surface = load_surface(shipped_or_given(cfg.surface_file))
            except ValueError as exc:
                raise ConfigError(f"parameter 'surface_file': {exc}") from None
        try:
            self._sim = Simulator(
                vehicle,
                dt_s=cfg.dt_s,
                controller=controller,
                initial_pose=(cfg.initial_x_m, cfg.initial_y_m, cfg.initial_yaw_rad),
                initial_beta=cfg.initial_beta_rad or None,
                contact_model=cfg.contact_model,
                surface=surface,
            )
        except ValueError as exc:
            raise ConfigError(f"the simulator refused the parameters: {exc}") from None
        self._config = cfg
        self._vehicle = vehicle
        self._n = n
        self._layout = JointLayout(n)
        self._steps_per_period = cfg.steps_per_period
        self._period_ns = cfg.steps_per_period * cfg.dt_ns
        self._diag_every = max(1, int(round(cfg.publish_rate_hz / cfg.diagnostics_rate_hz)))
        self._zeros = np.zeros(n)

        # Sim time is an integer count of nanoseconds that only moves forward (reset included).
        self._t_ns = 0
        self._periods = 0
        self._out = None
        self._published_beta = self._sim.state.beta
        self._last_command_ns = 0
        self._braking = False
        self._released = True  # lockstep: the first period runs without setpoints
        self._pending = None  # lockstep: (kind, a, b) to apply when the period starts
        self._free_timer = None  # real_time_factor 0: steps while no controller answers
        self._sync_timer = None  # real_time_factor 0: deadline of a controller's answer
        self._synced = False  # real_time_factor 0: a controller answers every period
        self._missed_answers = 0
        self._waiting_since = None
        self._model_failures = 0
        self._worst = None  # per-pod worst traction rows since the last diagnostics
        self._warnings = ThrottledWarnings(self.get_logger())

        # Real-time pacing and its accounting.
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._wall_ref_ns = None
        self._sim_ref_ns = 0
        self._overruns = 0
        self._lost_ns = 0
        self._rtf_window = (time.monotonic(), 0)
        self._rtf_measured = float("nan")

        self._joint_pub = self.create_publisher(JointState, "joint_states", 10)
        self._odom_pub = self.create_publisher(Odometry, "odom", 10)
        self._traction_pub = self.create_publisher(Float64MultiArray, "traction", 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._clock_pub = (
            self.create_publisher(ClockMsg, "/clock", 10) if cfg.publish_clock else None
        )
        self._joint_msg = None
        self._odom_msg = None
        # joint_states and odom are published as bytes filled into a template of the rmw's own
        # serialization (CdrTemplate): the message objects cost more than the rest of a period.
        try:
            self._joint_cdr = joint_state_template(
                self._layout.names, ("position", "velocity", "effort")
            )
            self._odom_cdr = odometry_template(cfg.odom_frame_id, cfg.base_frame_id)
        except ValueError as exc:
            self._joint_cdr = self._odom_cdr = None
            self.get_logger().warning(f"publishing message objects: {exc}")
        self._traction_msg = None
        self._clock_msg = ClockMsg()
        self._viz = VizPublisher(self, vehicle, self._period_ns, cfg.markers_rate_hz,
                                 cfg.publish_tf, cfg.odom_frame_id, cfg.base_frame_id)

        if cfg.control_mode == "torque":
            self.create_subscription(JointState, "pod_torques", self._on_torques, 10)
        else:
            self.create_subscription(JointState, "pod_setpoints", self._on_setpoints, 10)
        self.create_subscription(WrenchStamped, "external_wrench", self._on_wrench, 10)
        self.create_service(Trigger, "~/reset", self._on_reset)

        if cfg.real_time_factor > 0.0:
            wall_period_s = 1.0 / (cfg.publish_rate_hz * cfg.real_time_factor)
            # The schedule is the timer's own grid: rcl fires a timer at whole periods from its
            # creation (skipping missed ones, never drifting). Read before create_timer, the
            # anchor is at or just before the timer's start, so a call on its grid point finds
            # its period due and only a call a whole period late is an overrun.
            self._wall_period_ns = int(float(wall_period_s) * 1e9)  # as rclpy converts it
            self._timer_anchor_ns = self._steady.now().nanoseconds
            self.create_timer(wall_period_s, self._on_realtime_timer, clock=self._steady)
        elif not cfg.lockstep:
            # Always ready: one period per executor callback, other callbacks run in between.
            self._free_timer = self.create_timer(0.0, self._on_fast, clock=self._steady)
            if cfg.fast_sync_timeout_s > 0.0:
                self._sync_timer = self.create_timer(
                    cfg.fast_sync_timeout_s,
                    self._on_sync_timeout,
                    clock=self._steady,
                    autostart=False,
                )
        if cfg.lockstep:
            self.create_timer(0.05, self._on_lockstep_watchdog, clock=self._steady)

        self._publish_outputs()
        pace = (
            "as fast as possible"
            if cfg.real_time_factor == 0.0
            else f"{cfg.real_time_factor:g} x real time"
        )
        self.get_logger().info(
            f"{n} pods, dt {cfg.dt_s:g} s, {cfg.publish_rate_hz:g} Hz, {pace}"
            + (", publishing /clock" if cfg.publish_clock else "")
            + (", lockstep" if cfg.lockstep else "")
            + f", {cfg.control_mode} control"
        )

    def configure_realtime_scheduling(self) -> bool:
        """Ask for SCHED_FIFO at ``thread_priority`` for the calling thread (and the threads it
        starts afterwards, such as the executor's timer thread); True if granted.

        The plant process (``main``) calls it before it builds its executor, when
        ``real_time_factor > 0``; a node built inside another program leaves that program's
        scheduling alone unless it calls this itself.
        """
        priority = self._config.thread_priority
        if self._config.real_time_factor <= 0.0 or priority <= 0:
            return False
        if not hasattr(os, "sched_setscheduler"):
            return False
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        except (PermissionError, OSError) as exc:
            self.get_logger().warning(
                f"could not enable SCHED_FIFO priority {priority} ({exc.strerror}): running at "
                "normal priority, so a busy machine can delay periods (step overruns). Allow "
                "it with an rtprio limit (limits.conf) or CAP_SYS_NICE, or set thread_priority "
                "to 0 to stop asking"
            )
            return False
        self.get_logger().info(f"SCHED_FIFO priority {priority}")
        return True

    # ---------------------------------------------------------------------------- properties
    @property
    def config(self) -> PlantConfig:
        """The validated parameters in force."""
        return self._config

    @property
    def vehicle(self):
        """The simulated model ``Vehicle`` (motor overrides applied)."""
        return self._vehicle

    @property
    def simulator(self):
        """The model ``Simulator`` (read its ``state``; do not step it from outside)."""
        return self._sim

    @property
    def sim_time_ns(self) -> int:
        """Current simulation time stamp, ns (monotonic, survives ``~/reset``)."""
        return self._t_ns

    @property
    def step_overruns(self) -> int:
        """Timer calls that had to catch up more than one control period."""
        return self._overruns

    @property
    def lost_time_s(self) -> float:
        """Backlog dropped because it exceeded ``max_catch_up_s``."""
        return self._lost_ns * 1e-9

    @property
    def rejected_messages(self) -> dict[str, int]:
        """Counts of rejected messages per topic."""
        return dict(self._warnings.counts)

    # ---------------------------------------------------------------------------- params
    def _on_config(self, config: PlantConfig) -> None:
        self._config = config

    # ---------------------------------------------------------------------------- inputs
    def _on_setpoints(self, msg: JointState) -> None:
        try:
            beta_dot, phi_dot = self._layout.read(msg, "velocity")
            beta = None
            if self._config.lockstep and len(msg.position):
                beta, _ = self._layout.read(msg, "position", joints="steer", finite=False)
        except MessageError as exc:
            self._warnings.warn("pod_setpoints", f"pod_setpoints rejected: {exc}")
            return
        self._on_setpoint_values(stamp_to_ns(msg.header.stamp), beta_dot, phi_dot, beta)

    def _on_setpoint_values(self, stamp_ns: int, beta_dot, phi_dot, beta) -> None:
        """Valid rate setpoints stamped ``stamp_ns``, computed for steering angles ``beta``."""
        if self._config.lockstep:
            if stamp_ns != self._t_ns or self._released:
                return
            if beta is not None and not np.array_equal(beta, self._published_beta):
                return  # computed for an older beta: the kinematics sends it again
            self._pending = ("velocity", beta_dot, phi_dot)
            self._release()
            return
        self._apply("velocity", beta_dot, phi_dot)
        self._on_answer(stamp_ns)

    def _on_torques(self, msg: JointState) -> None:
        try:
            tau_steer, tau_wheel = self._layout.read(msg, "effort")
        except MessageError as exc:
            self._warnings.warn("pod_torques", f"pod_torques rejected: {exc}")
            return
        if self._config.lockstep:
            if stamp_to_ns(msg.header.stamp) != self._t_ns or self._released:
                return
            self._pending = ("torque", tau_steer, tau_wheel)
            self._release()
            return
        self._apply("torque", tau_steer, tau_wheel)
        self._on_answer(stamp_to_ns(msg.header.stamp))

    def _apply(self, kind: str, a: np.ndarray, b: np.ndarray) -> None:
        if kind == "velocity":
            self._sim.set_setpoints(a, b)
        else:
            self._sim.set_torques(a, b)
        self._last_command_ns = self._t_ns
        if self._braking:
            self._braking = False
            self.get_logger().info(f"{kind} commands received again: braking released")

    def _release(self) -> None:
        self._released = True
        self._waiting_since = None
        if self._config.real_time_factor == 0.0:
            self._advance(1)

    def _on_answer(self, stamp_ns: int) -> None:
        """real_time_factor 0, no lockstep: step on as soon as the controller has answered."""
        if self._sync_timer is None:
            return
        if not self._t_ns - 2 * self._period_ns <= stamp_ns <= self._t_ns:
            return  # not an answer to a recent state (lagging, or stamped on another clock)
        if not self._synced:
            self._synced = True
            self._free_timer.cancel()
            self._sync_timer.reset()
            self.get_logger().info("a controller answers every period: stepping in sync with it")
        if stamp_ns == self._t_ns:
            self._missed_answers = 0
            self._advance(1)

    def _on_sync_timeout(self) -> None:
        """No answer within fast_sync_timeout_s: step on; after 3 misses, free-run again."""
        if not self._synced:
            self._sync_timer.cancel()
            return
        self._missed_answers += 1
        if self._missed_answers >= 3:
            self._synced = False
            self._sync_timer.cancel()
            self._free_timer.reset()
            self.get_logger().info(
                "the controller stopped answering each period: free-running as fast as possible"
            )
            return
        self._advance(1)

    def _on_wrench(self, msg: WrenchStamped) -> None:
        try:
            wrench, frame_id = wrench_to_array(msg)
        except MessageError as exc:
            self._warnings.warn("external_wrench", f"external_wrench rejected: {exc}")
            return
        if frame_id in ("", self._config.base_frame_id):
            frame = "body"
        elif frame_id == self._config.odom_frame_id:
            frame = "world"
        else:
            self._warnings.warn(
                "external_wrench",
                f"external_wrench rejected: frame_id {frame_id!r} is neither "
                f"{self._config.base_frame_id!r} (body axes) nor {self._config.odom_frame_id!r} "
                "(world axes)",
            )
            return
        self._sim.set_wrench(wrench, frame=frame)

    def _on_reset(self, request, response):
        self._sim.reset()
        self._sim.set_wrench(np.zeros(3))
        self._last_command_ns = self._t_ns
        self._braking = False
        self._out = None
        self._worst = None
        self._viz.reset()
        if self._config.lockstep and self._periods > 0:
            self._released = False
            self._pending = None
        self._publish_outputs()
        pose = self._sim.state.pose_world
        response.success = True
        response.message = (
            f"vehicle reset to x={pose[0]:g} m, y={pose[1]:g} m, yaw={pose[2]:g} rad at sim "
            f"time {self._t_ns * 1e-9:.3f} s"
        )
        self.get_logger().info(response.message)
        return response

    # ---------------------------------------------------------------------------- pacing
    def _on_fast(self) -> None:
        """real_time_factor 0: one period per callback, then yield to the executor."""
        self._advance(1)

    def _restart_schedule(self, now_ns: int) -> None:
        """Start the real-time schedule at the timer's last grid point: sim time t from there."""
        grid = (now_ns - self._timer_anchor_ns) // self._wall_period_ns
        self._wall_ref_ns = self._timer_anchor_ns + grid * self._wall_period_ns
        self._sim_ref_ns = self._t_ns

    def _on_realtime_timer(self) -> None:
        now_ns = self._steady.now().nanoseconds
        cfg = self._config
        if self._wall_ref_ns is None:
            self._restart_schedule(now_ns)  # the first call: nothing is due before it
        # One control period is due per timer grid point passed since the schedule started.
        due_ns = self._sim_ref_ns + (
            (now_ns - self._wall_ref_ns) // self._wall_period_ns
        ) * self._period_ns
        periods = (due_ns - self._t_ns) // self._period_ns
        if periods <= 0:
            return
        if periods > 1:
            self._overruns += 1
        max_periods = max(1, int(cfg.max_catch_up_s * 1e9) // self._period_ns)
        if periods > max_periods:
            dropped = (periods - max_periods) * self._period_ns
            self._lost_ns += dropped
            self._sim_ref_ns -= dropped  # the schedule moves on; the loss is reported
            self._warnings.warn(
                "lost_time",
                f"simulation {periods * self._period_ns * 1e-9:.3f} s behind the wall clock: "
                f"dropped {dropped * 1e-9:.3f} s (total lost {self.lost_time_s:.3f} s); "
                "lower real_time_factor or publish_rate_hz",
            )
            periods = max_periods
        done = self._advance(periods)
        if done < periods and self._config.lockstep:
            # Waiting for the controller is not lag: restart the schedule from here.
            self._restart_schedule(now_ns)

    def _on_lockstep_watchdog(self) -> None:
        """Lockstep: run a released period (t = 0) or, while waiting, publish again."""
        if self._released:
            if self._config.real_time_factor == 0.0:
                self._advance(1)
            return
        now = time.monotonic()
        if self._waiting_since is None:
            self._waiting_since = now
            return
        if now - self._waiting_since >= 1.0:
            self._publish_outputs()
            self._warnings.warn(
                "lockstep",
                f"lockstep: waiting for pod_setpoints stamped {self._t_ns * 1e-9:.3f} s (is a "
                "kinematics node running with use_sim_time:=true and rate_hz = publish_rate_hz?)",
            )

    # ---------------------------------------------------------------------------- stepping
    def _advance(self, periods: int) -> int:
        """Advance up to ``periods`` control periods; return how many were done."""
        done = 0
        cfg = self._config
        while done < periods:
            if cfg.lockstep:
                if not self._released:
                    break
                if self._pending is not None:
                    self._apply(*self._pending)
                    self._pending = None
            elif (
                cfg.setpoint_timeout_s > 0.0
                and not self._braking
                and self._t_ns - self._last_command_ns > cfg.setpoint_timeout_s * 1e9
            ):
                self._braking = True
                self._sim.set_setpoints(self._zeros, self._zeros)
                topic = "pod_torques" if cfg.control_mode == "torque" else "pod_setpoints"
                self.get_logger().warning(
                    f"no valid {topic} for {cfg.setpoint_timeout_s:g} s of sim time: the motors "
                    "brake to zero speed"
                )
            try:
                self._out = self._sim.step(self._steps_per_period)
            except FloatingPointError as exc:
                self._model_failures += 1
                self._sim.set_wrench(np.zeros(3))
                self._sim.set_setpoints(self._zeros, self._zeros)
                self._braking = True
                self._warnings.warn(
                    "model", f"model step failed ({exc}): wrench cleared, motors braking"
                )
            self._t_ns += self._period_ns
            self._periods += 1
            done += 1
            if cfg.lockstep:
                self._released = False
            self._publish_outputs()
        if self._synced:
            self._sync_timer.reset()
        return done

    # ---------------------------------------------------------------------------- outputs
    def _publish_outputs(self) -> None:
        # Outputs nobody subscribes to are not built (see the module docstring); joint_states
        # always is, since lockstep matches the setpoints against the beta it carries.
        state = self._sim.state
        stamp_ns = self._t_ns if self._config.publish_clock else self.get_clock().now().nanoseconds
        stamp = ns_to_stamp(stamp_ns)
        n = self._n
        out = self._out
        beta = np.angle(np.exp(1j * state.beta))  # (-pi, pi]; exact for wrapped input
        beta = np.where(beta == -np.pi, np.pi, beta)
        self._published_beta = beta
        u = state.u
        effort = (
            (out.tau_steer_Nm, out.tau_wheel_Nm) if out is not None else (self._zeros, self._zeros)
        )
        if self._joint_cdr is not None:  # serialized from a template: see CdrTemplate
            self._joint_pub.publish(self._joint_cdr.encode(
                stamp_ns,
                position=joint_order(beta, state.phi),
                velocity=joint_order(u[3 : 3 + n], u[3 + n : 3 + 2 * n]),
                effort=joint_order(*effort),
            ))
        else:
            self._joint_msg = self._layout.message(
                stamp,
                position=(beta, state.phi),
                velocity=(u[3 : 3 + n], u[3 + n : 3 + 2 * n]),
                effort=effort,
                msg=self._joint_msg,
            )
            self._joint_pub.publish(self._joint_msg)
        if self._odom_pub.get_subscription_count():
            if self._odom_cdr is not None:
                self._odom_pub.publish(
                    self._odom_cdr.encode(stamp_ns, **odometry_blocks(state.pose_world, u[0:3]))
                )
            else:
                self._odom_msg = odometry_msg(
                    stamp,
                    self._config.odom_frame_id,
                    self._config.base_frame_id,
                    state.pose_world,
                    u[0:3],
                    msg=self._odom_msg,
                )
                self._odom_pub.publish(self._odom_msg)
        if out is not None:
            table = out.table(TRACTION_ROW_FIELDS)
            if self._traction_pub.get_subscription_count():
                self._traction_msg = traction_msg(table, msg=self._traction_msg)
                self._traction_pub.publish(self._traction_msg)
            if self._worst is None:
                self._worst = table.copy()
            else:
                # The worst period per pod: sliding first, then the highest utilisation.
                slide, worst_slide = table[:, _SLIDING], self._worst[:, _SLIDING]
                worse = (slide > worst_slide) | (
                    (slide == worst_slide)
                    & ~(table[:, _UTILIZATION] <= self._worst[:, _UTILIZATION]))
                self._worst[worse] = table[worse]
        self._viz.update(self._t_ns, stamp, state, out)
        if self._clock_pub is not None:
            self._clock_msg.clock = stamp
            self._clock_pub.publish(self._clock_msg)
        if self._periods % self._diag_every == 0:
            if self._diag_pub.get_subscription_count():
                self._publish_diagnostics(stamp)
            else:
                self._worst = None  # the next report covers the periods from now on

    def _publish_diagnostics(self, stamp) -> None:
        statuses = []
        hardware_id = self.get_fully_qualified_name()
        if self._worst is not None:
            statuses += traction_statuses(self._worst, hardware_id)
            self._worst = None
        now = time.monotonic()
        t0, sim0 = self._rtf_window
        if now - t0 >= 0.5:
            self._rtf_measured = (self._t_ns - sim0) * 1e-9 / (now - t0)
            self._rtf_window = (now, self._t_ns)
        residual = self._out.constraint_residual_mps if self._out is not None else 0.0
        waiting = self._config.lockstep and not self._released
        values = {
            "sim_time_s": self._t_ns * 1e-9,
            "constraint_residual_mps": residual,
            "real_time_factor": self._rtf_measured,
            "real_time_factor_target": self._config.real_time_factor,
            "step_overruns": self._overruns,
            "lost_time_s": self.lost_time_s,
            "setpoint_age_s": (self._t_ns - self._last_command_ns) * 1e-9,
            "braking": self._braking,
            "lockstep_waiting": waiting,
            "rejected_messages": self._warnings.total(),
            "model_failures": self._model_failures,
            "control_mode": self._config.control_mode,
        }
        if self._model_failures or self._lost_ns:
            level, text = ERROR, "model failure" if self._model_failures else "real time lost"
        elif self._braking:
            level, text = WARN, "no setpoints: braking to zero speed"
        else:
            level, text = OK, "running"
        statuses.append(diagnostic_status(VEHICLE_STATUS_NAME, level, text, values, hardware_id))
        self._diag_pub.publish(diagnostic_array(stamp, statuses))


def _process_node() -> PlantNode:
    node = PlantNode()
    node.configure_realtime_scheduling()
    return node


def main(args: list[str] | None = None) -> int:
    """Run the plant node (``args``: full argv, program name first)."""
    return run_node(_process_node, args)
