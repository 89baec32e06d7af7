"""Desired joint trajectory from a look direction, compensated for vehicle motion.

The pointing computer believes the satellite is at ``(az, el)`` in NED. For vehicle
attitude ``e = (roll, pitch, yaw)`` the desired boresight frame in the vehicle is
``R_nb(e)^T R_look(az, el)`` and eqs (4)-(6) give ``q_d = (q_az, 0, q_el)``.

Its derivatives follow by AD along the motion: with ``z = (t, e)``,
``dz/dt = (1, de/dt)`` and ``d2z/dt2 = (0, d2e/dt2)``, where the Euler rates come from
the body rates, ``de/dt = E(e)^-1 w`` and ``d2e/dt2 = E^-1 (dw - dE/dt de/dt)``.
The look direction itself may move with time (a conical scan) through ``t``.
"""

from __future__ import annotations

import casadi as ca

from .. import kinematics as kin

__all__ = ["joint_reference", "euler_rates", "look_to_joint_jacobian"]


def euler_rates(attitude, w, dw):
    """``(de/dt, d2e/dt2)`` of ZYX Euler angles from body rates and accelerations."""
    E = kin.euler_rates_to_body(attitude)
    de = ca.solve(E, w)
    dE = ca.reshape(ca.jtimes(ca.reshape(E, 9, 1), attitude, de), 3, 3)
    dde = ca.solve(E, dw - ca.mtimes(dE, de))
    return de, dde


def _qd_of(az, el, attitude):
    R = ca.mtimes(kin.rotation_nb(attitude[0], attitude[1], attitude[2]).T,
                  kin.look_rotation(az, el))
    q_az, q_el, _ = kin.inverse_kinematics(R)
    return ca.vertcat(q_az, 0, q_el)


def joint_reference(t, look, attitude, w, dw):
    """``(q_d, dq_d, ddq_d)`` for a look direction ``look(t) = (az, el)``.

    Parameters
    ----------
    t : SX scalar
        Time; ``look`` may depend on it (scan patterns).
    look : SX 2-vector
        Look direction in NED [rad], an expression of ``t`` and constants.
    attitude, w, dw : SX 3-vectors
        Vehicle Euler angles, body rates, body angular accelerations.
    """
    de, dde = euler_rates(attitude, w, dw)
    qd = _qd_of(look[0], look[1], attitude)
    z = ca.vertcat(t, attitude)
    dz = ca.vertcat(1, de)
    ddz = ca.vertcat(0, dde)
    # dq_d = (dq_d/dz) v with v a free symbol, so that differentiating it again along
    # z does not also differentiate the rates hidden in dz (they move by ddz).
    v = ca.SX.sym("v_ref", z.numel())
    dqd_v = ca.jtimes(qd, z, v)
    ddqd_v = ca.jtimes(dqd_v, z, dz) + ca.jtimes(dqd_v, v, ddz)
    dqd, ddqd = ca.substitute([dqd_v, ddqd_v], [v], [dz])
    return qd, dqd, ddqd


def look_to_joint_jacobian(look, attitude):
    """``d q_d / d (az, el)`` (3x2): how a look-direction change maps to the joints."""
    az, el = ca.SX.sym("az_j"), ca.SX.sym("el_j")
    qd = _qd_of(az, el, attitude)
    J = ca.jacobian(qd, ca.vertcat(az, el))
    return ca.substitute(J, ca.vertcat(az, el), look)
