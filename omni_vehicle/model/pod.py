"""One pod's parameters: its motors (:class:`MotorLimits`), tire (:class:`Tire`,
:class:`TireMaterial`) and the :class:`Pod` itself (frozen, validated dataclasses).

A pod is a powered caster: a steering motor turns it about its axis at ``position_m``, a wheel
motor drives its wheel at ``offset_m`` behind that axis. Every field is SI with the unit in its
name; the defaults are those of ``docs/model.md`` ("Default vehicle"). :mod:`.vehicle` puts N of
them on a chassis and reads them from YAML.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from ._validate import _check_finite, _check_positive, _set

#: Pound to kilogram (exact).
LB_KG = 0.45359237
#: Pounds per square inch to pascal.
PSI_PA = 6894.757293168361
#: 1 mph in m/s: the paper's top speed.
MPH_MPS = 0.44704

ROLLING_COEFFICIENTS = {
    # Eq. 25 as derived in the text (rolled angle 2 x_0 / R_o per load cycle): 2^(-5/3).
    "derived": 2.0 ** (-5.0 / 3.0),
    # Eq. 25 as printed: sqrt(1/2) cbrt(1/sqrt 2) = 2^(-2/3) (reproduces the paper's numbers).
    "printed": 2.0 ** (-2.0 / 3.0),
}


@dataclass(frozen=True)
class MotorLimits:
    """Limits of one joint motor, at the joint (after any gearbox).

    Attributes
    ----------
    torque_Nm : float
        Peak torque magnitude, N m (> 0).
    speed_radps : float
        Maximum joint speed, rad/s (> 0): no torque is produced that drives the joint further
        past it; velocity setpoints are clamped to it.
    power_W : float
        Maximum mechanical power ``|tau * omega|``, W (> 0).
    """

    torque_Nm: float
    speed_radps: float
    power_W: float

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            _check_positive(f.name, getattr(self, f.name))
            _set(self, f.name, float(getattr(self, f.name)))


# Default motor limits, justified from the default vehicle's numbers:
# - Wheel speed: 1 mph = 0.447 m/s over r = 0.2032 m is 2.2 rad/s; a spin of 0.3 rad/s adds
#   ~0.35 m/s at the corners (|p| ~ 1.2 m), so 4.0 rad/s (0.81 m/s at the tread) leaves margin.
# - Wheel torque: traction is mu F_z = 0.57 * 16.7 kN = 9.5 kN per wheel, i.e. 1930 N m at the
#   axle. 1000 N m per wheel (4.9 kN, about half the traction) gives 4 * 4.9 kN / 6804 kg =
#   2.9 m/s^2 (0 -> 1 mph in 0.16 s) and cannot break traction on level ground at even load.
# - Wheel power: 1000 N m at 2.2 rad/s is 2.2 kW; 2.5 kW lets full torque reach top speed.
# - Steer speed: the lateral row needs beta_dot up to |v| / d = 0.447 / 0.15 = 3 rad/s, plus the
#   body yaw rate, so 6.0 rad/s.
# - Steer torque: the turning friction torque is ~140 N m at static load (Eq. 30) and the lateral
#   ground force per wheel is steer torque / d (1.5 kN of lateral push per wheel at 0.9 m/s^2 is
#   230 N m), so 500 N m.
# - Steer power: 500 N m at 3 rad/s = 1.5 kW.
DEFAULT_WHEEL_MOTOR = MotorLimits(torque_Nm=1000.0, speed_radps=4.0, power_W=2500.0)
DEFAULT_STEER_MOTOR = MotorLimits(torque_Nm=500.0, speed_radps=6.0, power_W=1500.0)


@dataclass(frozen=True)
class Tire:
    """Press-on tire geometry (paper Sec. 4.1, Fig. 11).

    Attributes
    ----------
    outer_radius_m : float
        R_o, m.
    inner_radius_m : float
        R_i, m (0 < R_i < R_o); the tread thickness is t = R_o - R_i.
    width_m : float
        Tread width w, m.
    """

    outer_radius_m: float = 0.2032
    inner_radius_m: float = 0.1651
    width_m: float = 0.127

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            _check_positive(f.name, getattr(self, f.name))
            _set(self, f.name, float(getattr(self, f.name)))
        if self.inner_radius_m >= self.outer_radius_m:
            raise ValueError(
                f"inner_radius_m must be < outer_radius_m ({self.outer_radius_m!r}), "
                f"got {self.inner_radius_m!r}"
            )


@dataclass(frozen=True)
class TireMaterial:
    """Tread material (paper Sec. 4.1: Kastalon KAS67591AG polyurethane).

    Attributes
    ----------
    youngs_modulus_Pa : float
        E, Pa (9200 psi = 63.43 MPa).
    poisson_ratio : float
        nu, in [0, 0.5) (0.48 assumed); shear modulus G = E / (2 (1 + nu)) (Eq. 27).
    hysteresis : float
        Fraction of strain energy lost per load cycle, in [0, 1] (0.092).
    friction_coefficient : float
        mu, > 0 (0.57): static traction limit mu F_z (a pod sticks while its ground force stays
        inside this disc) and the sliding turning friction (Eq. 30).
    kinetic_friction_coefficient : float
        mu_k, the sliding friction coefficient of the ``friction`` contact model (a sliding pod
        feels mu_k F_z against its slip velocity), in (0, mu]; 0 (default) means mu_k = mu.
    """

    youngs_modulus_Pa: float = 63.43e6  # 9200 psi
    poisson_ratio: float = 0.48
    hysteresis: float = 0.092
    friction_coefficient: float = 0.57
    kinetic_friction_coefficient: float = 0.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            _check_finite(f.name, getattr(self, f.name))
            _set(self, f.name, float(getattr(self, f.name)))
        _check_positive("youngs_modulus_Pa", self.youngs_modulus_Pa)
        if not 0.0 <= self.poisson_ratio < 0.5:
            raise ValueError(f"poisson_ratio must be in [0, 0.5), got {self.poisson_ratio!r}")
        if not 0.0 <= self.hysteresis <= 1.0:
            raise ValueError(f"hysteresis must be in [0, 1], got {self.hysteresis!r}")
        _check_positive("friction_coefficient", self.friction_coefficient)
        muk = self.kinetic_friction_coefficient
        if muk != 0.0 and not 0.0 < muk <= self.friction_coefficient:
            raise ValueError(
                f"kinetic_friction_coefficient must be 0 (= mu) or in (0, friction_coefficient "
                f"= {self.friction_coefficient!r}], got {muk!r}"
            )

    @property
    def kinetic_friction_value(self) -> float:
        """mu_k: ``kinetic_friction_coefficient``, or mu when it is 0."""
        muk = self.kinetic_friction_coefficient
        return self.friction_coefficient if muk == 0.0 else muk


@dataclass(frozen=True)
class Pod:
    """One OCILOW wheel pod (the conventions of docs/model.md).

    Attributes
    ----------
    position_m : tuple[float, float]
        Steering axis s_i = L_i (cos a_i, sin a_i) in the body frame, m; not at the origin
        (beta_i is measured from the radial direction a_i).
    offset_m : float
        d_i > 0, m: steering axis to wheel contact point, along the heading h_i.
    wheel_radius_m : float
        r_i > 0, m (the rolling radius; normally the tire's R_o).
    tire : Tire
        Tire geometry.
    mass_kg : float
        Pod mass (steering housing, wheel, motors), kg (>= 0).
    com_offset_m : float or None
        Pod centre of mass along h_i from the steering axis, m; ``None`` means at the wheel
        centre (= ``offset_m``), which is the default vehicle.
    yaw_inertia_kgm2 : float
        Pod yaw inertia about its centre of mass, kg m^2 (> 0); acts on the pod's absolute yaw
        rate theta_dot + beta_dot_i (ERRATA Eq. 9).
    spin_inertia_kgm2 : float
        Wheel spin inertia about the axle, kg m^2 (> 0).
    steer_motor, wheel_motor : MotorLimits
        Motor limits of the steering and the wheel joint.
    """

    position_m: tuple[float, float]
    offset_m: float = 0.15
    wheel_radius_m: float = 0.2032
    tire: Tire = field(default_factory=Tire)
    mass_kg: float = 250.0 * LB_KG
    com_offset_m: float | None = None
    yaw_inertia_kgm2: float = 4.0
    spin_inertia_kgm2: float = 0.6
    steer_motor: MotorLimits = DEFAULT_STEER_MOTOR
    wheel_motor: MotorLimits = DEFAULT_WHEEL_MOTOR

    def __post_init__(self) -> None:
        pos = self.position_m
        try:
            pos = tuple(pos)
        except TypeError:
            raise ValueError(f"position_m must be a pair (x, y) in m, got {pos!r}") from None
        if len(pos) != 2:
            raise ValueError(f"position_m must be a pair (x, y) in m, got {self.position_m!r}")
        for k, v in enumerate(pos):
            _check_finite(f"position_m[{k}]", v)
        pos = (float(pos[0]), float(pos[1]))
        if math.hypot(*pos) <= 1e-9:
            raise ValueError(
                f"position_m must not be at the origin (beta is measured from the radial "
                f"direction), got {self.position_m!r}"
            )
        _set(self, "position_m", pos)
        for name in ("offset_m", "wheel_radius_m", "yaw_inertia_kgm2", "spin_inertia_kgm2"):
            _check_positive(name, getattr(self, name))
            _set(self, name, float(getattr(self, name)))
        _check_positive("mass_kg", self.mass_kg, allow_zero=True)
        _set(self, "mass_kg", float(self.mass_kg))
        if self.com_offset_m is None:
            _set(self, "com_offset_m", self.offset_m)
        else:
            _check_finite("com_offset_m", self.com_offset_m)
            _set(self, "com_offset_m", float(self.com_offset_m))
        for name, cls in (("tire", Tire), ("steer_motor", MotorLimits),
                          ("wheel_motor", MotorLimits)):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"{name} must be a {cls.__name__}, got {getattr(self, name)!r}")

    @property
    def radius_m(self) -> float:
        """L_i = |s_i|, m."""
        return math.hypot(*self.position_m)

    @property
    def angle_rad(self) -> float:
        """a_i, the direction of s_i in the body frame, rad."""
        return math.atan2(self.position_m[1], self.position_m[0])
