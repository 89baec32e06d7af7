"""The ``BaseMotion`` block: vehicle attitude, body rates and angular accelerations.

By default the paper's base disturbance ``q_N = [6 sin(0.63 t), 5 sin(0.75 t),
3 sin(0.63 t)]`` deg, read as (roll, pitch, yaw). Body rates follow from the Euler
rates through the ZYX kinematics ``w = E(roll, pitch) d(roll, pitch, yaw)/dt`` and the
angular accelerations are their exact time derivative (AD), so the three outputs
are consistent to rounding.
"""

from __future__ import annotations

import casadi as ca

from . import kinematics as kin
from .block import Block, Variable, source_block
from .parameters import BASE_MOTION

__all__ = ["base_motion_block", "euler_angles", "VEHICLE_MOTION"]

#: The vehicle-motion signals: BaseMotion's outputs, and inputs of the gimbal and of
#: the controllers (which read them from the terminal's IMU).
VEHICLE_MOTION = (
    Variable("roll", "rad", "Vehicle roll (ZYX Euler).", display_unit="deg"),
    Variable("pitch", "rad", "Vehicle pitch (ZYX Euler).", display_unit="deg"),
    Variable("yaw", "rad", "Vehicle yaw (ZYX Euler).", display_unit="deg"),
    Variable("wx", "rad/s", "Vehicle body rate about x (forward).", display_unit="deg/s"),
    Variable("wy", "rad/s", "Vehicle body rate about y (right).", display_unit="deg/s"),
    Variable("wz", "rad/s", "Vehicle body rate about z (down).", display_unit="deg/s"),
    Variable("dwx", "rad/s2", "Vehicle body angular acceleration about x."),
    Variable("dwy", "rad/s2", "Vehicle body angular acceleration about y."),
    Variable("dwz", "rad/s2", "Vehicle body angular acceleration about z."),
)


def euler_angles(t, P):
    """``(roll, pitch, yaw)`` at time ``t`` [rad]: sinusoids plus a heading offset."""
    def axis(name):
        return P[f"{name}_amplitude"] * ca.sin(P[f"{name}_frequency"] * t + P[f"{name}_phase"])
    return ca.vertcat(axis("roll"), axis("pitch"), P["heading"] + axis("yaw"))


def _motion(t, P):
    e = euler_angles(t, P)
    w = ca.mtimes(kin.euler_rates_to_body(e), ca.jacobian(e, t))
    return ca.vertcat(e, w, ca.jacobian(w, t))


def base_motion_block() -> Block:
    """Build the ``BaseMotion`` block (no inputs, no state: a function of time)."""
    return source_block(
        "BaseMotion",
        "Vehicle stand-in: sinusoidal roll, pitch and yaw (the paper's q_N by default) "
        "with consistent body rates and angular accelerations.",
        BASE_MOTION, VEHICLE_MOTION, _motion)
