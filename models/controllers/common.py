"""What both controllers share: their interface, the tracking error, the torque limit."""

from __future__ import annotations

import casadi as ca

from .. import kinematics as kin
from ..base_motion import VEHICLE_MOTION
from ..block import Variable

__all__ = ["CONTROLLER_INPUTS", "torque_outputs", "split_inputs", "tracking_error",
           "controller_symbols", "filtered_error",
           "saturate", "wrap_angle", "actual_look", "transmit_conditions",
           "transmit_enable", "transmit_held_next", "TX_ENABLE",
           "TORQUE_OUTPUT_NAMES"]

_AXES = (("az", "azimuth"), ("cl", "canted-level"), ("el", "elevation"))

CONTROLLER_INPUTS = (
    *(Variable(f"q_{j}", "rad", f"Measured {n} joint angle.", display_unit="deg")
      for j, n in _AXES),
    *(Variable(f"dq_{j}", "rad/s", f"Measured {n} joint rate.", display_unit="deg/s")
      for j, n in _AXES),
    Variable("rf", "V", "Beacon receiver output.", 0.0),
    *VEHICLE_MOTION,
    *(Variable(f"tau_ext_{j}", "N.m", f"External torque added to the {n} command "
               "(feedforward, test excitation).") for j, n in _AXES),
)

TORQUE_OUTPUT_NAMES = ("tau_az", "tau_cl", "tau_el", "qd_az", "qd_cl", "qd_el")


TX_ENABLE = Variable("tx_enable", "1", "1: transmission allowed; 0: muted (beacon drop "
                     "above tx_drop or tracking error above tx_tracking_error, or both "
                     "fine for less than tx_hold).", 1.0)


def transmit_conditions(rf, e, P):
    """1 while the beacon is within ``tx_drop`` of its maximum and the joints track
    within ``tx_tracking_error``: what the terminal knows, never the true pointing
    error."""
    beacon_ok = rf >= P["rf_max"] - P["tx_drop"]
    tracking_ok = ca.mmax(ca.fabs(e)) <= P["tx_tracking_error"]
    return ca.logic_and(beacon_ok, tracking_ok)


def transmit_enable(ok, held, P):
    """``tx_enable``: the conditions hold now and have held for ``tx_hold`` (``held``,
    the time they have held so far; see :func:`transmit_held_next`)."""
    return ca.logic_and(ok, held >= P["tx_hold"] - 1e-9)


def transmit_held_next(ok, held, h, P):
    """Time the transmit conditions have held, one step later (0 when they fail)."""
    return ca.if_else(ok, ca.fmin(held + h, P["tx_hold"] + 1.0), 0.0)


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


def controller_symbols(n_state: int, parameters):
    """Symbols ``(t, h, x, u, p)`` of a controller block and ``P``, its named parameters."""
    t, h = ca.SX.sym("t"), ca.SX.sym("h")
    x = ca.SX.sym("x", n_state)
    u = ca.SX.sym("u", len(CONTROLLER_INPUTS))
    p = ca.SX.sym("p", len(parameters))
    return t, h, x, u, p, {v.name: p[i] for i, v in enumerate(parameters)}


def filtered_error(qd, dqd, s, P):
    """``(e, de, r, kv, lam)``: eq (8), its rate, ``r = de + lambda e`` (eq 9), and the
    per-axis gain vectors Kv and lambda."""
    lam = ca.vertcat(P["lambda_az"], P["lambda_cl"], P["lambda_el"])
    kv = ca.vertcat(P["kv_az"], P["kv_cl"], P["kv_el"])
    e, de = tracking_error(qd, dqd, s["q"], s["dq"])
    return e, de, de + lam * e, kv, lam


def saturate(tau, limit):
    """Clamp each torque to ``[-limit, limit]``."""
    return ca.fmin(ca.fmax(tau, -limit), limit)


def actual_look(q, attitude):
    """Where the boresight really points, ``(az, el)`` in NED, from joints and attitude."""
    az, el = kin.direction_az_el(kin.boresight_ned(q, attitude))
    return ca.vertcat(az, el)
