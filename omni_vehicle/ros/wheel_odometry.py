"""``joint_states`` -> ``wheel_odom``: the wheel odometry a node publishes, without the node.

:class:`JointStateOdometry` is owned by a node (the kinematics node publishes ``wheel_odom``):
it reads each sensor_msgs/JointState by joint name (``pod<i>_steer`` position = beta_i and
velocity = beta_dot_i, ``pod<i>_wheel`` velocity = phi_dot_i; see
:mod:`omni_vehicle.interfaces`), feeds :class:`omni_vehicle.model.odometry.WheelOdometry` at the
messages' header stamps, and builds the nav_msgs/Odometry (pose in ``frame_id``, twist in
``child_frame_id``, REP 105) with the covariance of the least-squares residual.

Stamps. The first message starts the integration (its twist, no motion). Each later message is
integrated over the time since the previous one. A message stamped at the previous stamp (a
duplicate) or with unusable joints raises :class:`~omni_vehicle.ros.conversions.MessageError`
(the state is unchanged: log it and carry on); a stamp earlier than the previous one means the
clock restarted (a plant reset, a replayed bag started again): the odometry restarts at its
initial pose from that message and says so through ``logger``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from omni_vehicle.model.odometry import DEFAULT_ROW_NOISE_MPS, WheelOdometry
from omni_vehicle.model.vehicle import Vehicle
from omni_vehicle.ros.conversions import (
    GROUND_TRUTH_VARIANCE,
    JointLayout,
    MessageError,
    odometry_msg,
    stamp_to_ns,
)

#: Flat indices of the (x, y, yaw) block in the row-major 6 x 6 covariance of geometry_msgs
#: (x, y, z, roll, pitch, yaw).
_PLANAR = np.array([6 * i + j for i in (0, 1, 5) for j in (0, 1, 5)])
_UNESTIMATED = np.diag(np.full(6, GROUND_TRUTH_VARIANCE)).ravel()


def planar_covariance(cov3: np.ndarray) -> np.ndarray:
    """A (3, 3) covariance of (x, y, yaw) as the 36 values of a geometry_msgs covariance.

    z, roll and pitch are not estimated: the vehicle is planar, so they are known to be zero and
    get :data:`~omni_vehicle.ros.conversions.GROUND_TRUTH_VARIANCE` on the diagonal.
    """
    out = _UNESTIMATED.copy()
    out[_PLANAR] = np.asarray(cov3, dtype=np.float64).ravel()
    return out


class JointStateOdometry:
    """Wheel odometry of JointState messages, as nav_msgs/Odometry (module docstring).

    Parameters
    ----------
    vehicle : Vehicle
        Geometry of the pods (the one the joint states come from).
    frame_id, child_frame_id : str
        Frames of the Odometry: the pose is in ``frame_id`` (``odom``), the twist in
        ``child_frame_id`` (``base_link``).
    initial_pose : sequence of 3 floats
        (X, Y, theta) where the integration starts (and restarts), m and rad.
    row_noise_mps : float
        Noise floor of one no-slip row, m/s (see :class:`WheelOdometry`).
    logger : object with a ``warning(str)`` method, optional
        Told when the odometry restarts after a stamp went backwards.

    Attributes
    ----------
    odometry : WheelOdometry
        The integrator (pose, twist, covariances, residual).
    restarts : int
        How many times a backwards stamp restarted the integration.
    """

    def __init__(self, vehicle: Vehicle, frame_id: str = "odom",
                 child_frame_id: str = "base_link", *,
                 initial_pose: Sequence[float] = (0.0, 0.0, 0.0),
                 row_noise_mps: float = DEFAULT_ROW_NOISE_MPS, logger=None):
        self.frame_id = str(frame_id)
        self.child_frame_id = str(child_frame_id)
        self.initial_pose = tuple(float(v) for v in initial_pose)
        self.odometry = WheelOdometry(vehicle, self.initial_pose, row_noise_mps=row_noise_mps)
        self._layout = JointLayout(vehicle.n_pods)
        self._logger = logger
        self._last_ns: int | None = None
        self._msg: Odometry | None = None  # filled again by every call (publish serialises it)
        self.restarts = 0

    def reset(self, pose_world: Sequence[float] | None = None) -> None:
        """Start again at ``pose_world`` (the initial pose if None) with the next message."""
        self.odometry.reset(self.initial_pose if pose_world is None else pose_world)
        self._last_ns = None

    def update(self, msg: JointState, build: bool = True) -> Odometry | None:
        """Integrate one JointState; the Odometry at its stamp (None with ``build=False``).

        The returned message is filled again by the next call: publish it (which serialises
        it) or copy it before then. ``build=False`` integrates without building the message
        (a node with no subscriber: the estimate stays right for a later one).

        Raises
        ------
        MessageError
            Missing or duplicate joints, lengths that do not match ``name``, non-finite
            positions or velocities, or a stamp equal to the previous one. The odometry is
            unchanged.
        """
        beta, _ = self._layout.read(msg, "position", joints="steer")
        beta_dot, phi_dot = self._layout.read(msg, "velocity")
        t_ns = stamp_to_ns(msg.header.stamp)
        last = self._last_ns
        if last is not None and t_ns == last:
            raise MessageError(f"stamp {t_ns * 1e-9:.9f} s repeats the previous one (duplicate)")
        if last is not None and t_ns < last:
            self.restarts += 1
            if self._logger is not None:
                self._logger.warning(
                    f"joint_states stamp went back from {last * 1e-9:.3f} s to "
                    f"{t_ns * 1e-9:.3f} s (clock restarted): wheel odometry restarts at "
                    f"{self.initial_pose}")
            self.reset()
            last = None
        if last is None:
            self.odometry.start(beta, beta_dot, phi_dot)
        else:
            self.odometry.update(beta, beta_dot, phi_dot, (t_ns - last) * 1e-9)
        self._last_ns = t_ns
        if not build:
            return None
        self._msg = self.message(msg.header.stamp, self._msg)
        return self._msg

    def message(self, stamp, msg: Odometry | None = None) -> Odometry:
        """The Odometry of the current estimate, stamped ``stamp`` (builtin_interfaces/Time).

        ``msg``: an Odometry to fill again instead of a new one.
        """
        o = self.odometry
        out = odometry_msg(stamp, self.frame_id, self.child_frame_id, o.pose_world,
                           o.twist_body, msg)
        out.pose.covariance = planar_covariance(o.pose_covariance)
        out.twist.covariance = planar_covariance(o.twist_covariance)
        return out
