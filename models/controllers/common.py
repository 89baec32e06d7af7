"""What both controllers share: their interface, the tracking error, the torque limit."""

from __future__ import annotations

import casadi as ca

from .. import kinematics as kin
from ..block import Variable

__all__ = ["CONTROLLER_INPUTS", "torque_outputs", "split_inputs", "tracking_error",
           "saturate", "wrap_angle", "actual_look", "transmit_enable", "TX_ENABLE",
           "TORQUE_OUTPUT_NAMES"]

_AXES = (("az", "azimuth"), ("cl", "canted-level"), ("el", "elevation"))

CONTROLLER_INPUTS = (
    *(Variable(f"q_{j}", "rad", f"Measured {n} joint angle.", display_unit="deg")
      for j, n in _AXES),
    *(Variable(f"dq_{j}", "rad/s", f"Measured {n} joint rate.", display_unit="deg/s")
      for j, n in _AXES),
    Variable("rf", "V", "Beacon receiver output.", 0.0),
    Variable("roll", "rad", "Vehicle roll (ZYX Euler), from the IMU.", display_unit="deg"),
    Variable("pitch", "rad", "Vehicle pitch (ZYX Euler), from the IMU.", display_unit="deg"),
    Variable("yaw", "rad", "Vehicle yaw (ZYX Euler), from the IMU.", display_unit="deg"),
    Variable("wx", "rad/s", "Vehicle body rate about x, from the IMU.", display_unit="deg/s"),
    Variable("wy", "rad/s", "Vehicle body rate about y, from the IMU.", display_unit="deg/s"),
    Variable("wz", "rad/s", "Vehicle body rate about z, from the IMU.", display_unit="deg/s"),
    Variable("dwx", "rad/s2", "Vehicle body angular acceleration about x (0 if unknown)."),
    Variable("dwy", "rad/s2", "Vehicle body angular acceleration about y (0 if unknown)."),
    Variable("dwz", "rad/s2", "Vehicle body angular acceleration about z (0 if unknown)."),
    *(Variable(f"tau_ext_{j}", "N.m", f"External torque added to the {n} command "
               "(feedforward, test excitation).") for j, n in _AXES),
)

TORQUE_OUTPUT_NAMES = ("tau_az", "tau_cl", "tau_el", "qd_az", "qd_cl", "qd_el")


TX_ENABLE = Variable("tx_enable", "1", "1: transmission allowed; 0: muted (beacon drop "
                     "above tx_drop or tracking error above tx_tracking_error).", 1.0)


def transmit_enable(rf, e, P):
    """``tx_enable``: 1 while the beacon is within ``tx_drop`` of its maximum and the
    joints track within ``tx_tracking_error``; never from the true pointing error."""
    beacon_ok = rf >= P["rf_max"] - P["tx_drop"]
    tracking_ok = ca.mmax(ca.fabs(e)) <= P["tx_tracking_error"]
    return ca.logic_and(beacon_ok, tracking_ok)


def torque_outputs():
    """The contract outputs of every controller: torques and desired joint angles."""
    return (*(Variable(f"tau_{j}", "N.m", f"Torque command, {n}.") for j, n in _AXES),
            *(Variable(f"qd_{j}", "rad", f"Desired joint angle q_d, {n}.", display_unit="deg")
              for j, n in _AXES))


def split_inputs(u):
    """Named slices of the controller input vector."""
    return {"q": u[0:3], "dq": u[3:6], "rf": u[6], "attitude": u[7:10], "w": u[10:13],
            "dw": u[13:16], "tau_ext": u[16:19]}


def wrap_angle(a):
    """Angle wrapped to (-pi, pi]."""
    return ca.atan2(ca.sin(a), ca.cos(a))


def tracking_error(qd, dqd, q, dq):
    """``e = q_d - q`` (eq 8, azimuth wrapped) and its rate."""
    e = ca.vertcat(wrap_angle(qd[0] - q[0]), qd[1] - q[1], qd[2] - q[2])
    return e, dqd - dq


def saturate(tau, limit):
    """Clamp each torque to ``[-limit, limit]``."""
    return ca.fmin(ca.fmax(tau, -limit), limit)


def actual_look(q, attitude):
    """Where the boresight really points, ``(az, el)`` in NED, from joints and attitude."""
    az, el = kin.direction_az_el(kin.boresight_ned(q, attitude))
    return ca.vertcat(az, el)
