"""The ``NnController`` block: the paper's neural-network controller, eqs (8)-(22).

``tau = W^T sigma(V^T x) + Kv r - v - v_rf`` (eq 17), with ``r = de + lambda e``
(eq 9), the robustifying ``v = -Kz (|Z| + Zm) r`` (eq 20) and the RF robustifying
``v_rf = -K_rf |Z| |RF| d`` (eq 21), ``d`` the per-axis direction found by scanning.
The weights are tuned inside the block by eqs (18)-(19) (forward Euler, 1 ms).

Two variants (parameter ``variant``):

* 0, ``literal``: the equations as printed. ``zeta_1 = dq_d + lambda de``; eq (21)
  with ``RF``; the ``kappa_rf |RF|`` decay; the direction of each axis from a short
  step track at the start (a conical scan for ``direction_time``, then its signs
  are latched and the scan stops), as Sec. IV describes.
* 1, ``default``: the same structure made to work. ``zeta_1 = ddq_d + lambda de``
  (Lewis's form); eq (21) as ``v_rf = -K_rf_scaled |Z| sqrt(rf_max eRF) d`` with
  ``eRF = rf_max - RF`` (eRF in the decay too), so the push vanishes on the peak and
  grows with the distance to it; the direction is the continuous conical-scan
  gradient (a unit vector, re-estimated all the time, so the antenna cannot push
  through the peak); the reference is handed over to where the antenna really points
  while the beacon is locked (the paper's Conclusions recommend it), which removes the
  PD loop's opposition to v_rf and with it the residual error; and
  ``Kv + Kz (|Z| + Zm)`` is capped at ``kd_max``, inside the sampled loop's stability
  limit. The README gives each change's evidence.

The reference ``q_d`` comes from inverse kinematics (eqs 4-6) of the look direction,
compensated for the vehicle attitude, with consistent ``dq_d`` and ``ddq_d``.
"""

from __future__ import annotations

import casadi as ca

from ..block import Block, Variable
from ..parameters import NN_CONTROLLER
from . import neural as nn
from .common import (CONTROLLER_INPUTS, TX_ENABLE, actual_look, controller_symbols,
                     filtered_error, saturate, split_inputs, torque_outputs,
                     transmit_conditions, transmit_enable, transmit_held_next, wrap_angle)
from .reference import joint_reference, look_to_joint_jacobian
from .scan import demodulator_derivatives, scan_offset, unit_direction

__all__ = ["nn_controller_block", "MAX_STEP", "SCAN_SHRINK_LEVEL"]

MAX_STEP = 1e-3
#: Beacon drop [V] (eRF) at and above which the scan uses its full radius; below it
#: the radius shrinks linearly to scan_radius_min (0.5 V = 1 dB = 0.5 deg off).
SCAN_SHRINK_LEVEL = 0.5

# state layout: weights | rf mean | scan gradient (xel, el) | look (az, el) | latched dir
_I_MEAN = nn.N_WEIGHTS
_I_GRAD = slice(_I_MEAN + 1, _I_MEAN + 3)
_I_LOOK = slice(_I_MEAN + 3, _I_MEAN + 5)
_I_DIR = slice(_I_MEAN + 5, _I_MEAN + 7)
_I_AGE = _I_MEAN + 7
_I_TX = _I_MEAN + 8  # time the transmit conditions have held
N_STATE = _I_MEAN + 9
#: The RF push waits for the scan demodulator to settle: off for PUSH_DELAY scan
#: time constants after start, then ramps in over as many again.
PUSH_DELAY = 2.0

_DIAGNOSTICS = (
    Variable("r_norm", "1", "Norm of the filtered tracking error r (rad/s)."),
    Variable("z_norm", "1", "Norm of the NN weights |Z|."),
    Variable("v_rf_az", "N.m", "RF robustifying torque -v_rf on azimuth."),
    Variable("v_rf_el", "N.m", "RF robustifying torque -v_rf on elevation."),
    Variable("dir_xel", "1", "Direction to the beacon peak, cross-elevation component."),
    Variable("dir_el", "1", "Direction to the beacon peak, elevation component."),
    Variable("look_az", "rad", "Reference look azimuth (after handover).", display_unit="deg"),
    Variable("look_el", "rad", "Reference look elevation (after handover).",
             display_unit="deg"),
)


def _laws(t, x, u, P):
    """Torque, outputs and state derivatives shared by ``output`` and ``step``."""
    s = split_inputs(u)
    literal = P["variant"] < 0.5
    beacon_on = ca.logic_and(P["rf_enable"] > 0.5, s["rf"] > P["rf_threshold"])
    weights, rf_mean = x[0:nn.N_WEIGHTS], x[_I_MEAN]
    grad, look, dir_latched, age = x[_I_GRAD], x[_I_LOOK], x[_I_DIR], x[_I_AGE]
    e_rf = P["rf_max"] - s["rf"]
    # the push and the scan radius use the level averaged over the scan (the rf mean the
    # demodulator keeps): raw beacon noise would push the antenna about at random
    e_rf_mean = P["rf_max"] - rf_mean

    # conical scan: full circle in the literal variant until the directions latch;
    # in the default variant it shrinks toward the peak
    shrink = ca.fmin(ca.fmax(e_rf_mean, 0) / SCAN_SHRINK_LEVEL, 1)
    radius_default = P["scan_radius_min"] + (P["scan_radius"] - P["scan_radius_min"]) * shrink
    scanning = ca.if_else(literal, age < P["direction_time"], 1) * (P["rf_enable"] > 0.5)
    # the scan fades in over 0.1 s so that it starts without a jump in dq_d
    fade_in = 1 - ca.exp(-age / 0.1)
    radius = scanning * fade_in * ca.if_else(literal, P["scan_radius"], radius_default)
    look_cmd = look + scan_offset(t, radius, P["scan_frequency"], look[1])

    qd, dqd, ddqd = joint_reference(t, look_cmd, s["attitude"], s["w"], s["dw"])
    e, de, r, kv, lam = filtered_error(qd, dqd, s, P)

    zeta1 = ca.if_else(literal, dqd, ddqd) + lam * de
    zeta2 = dqd + lam * e
    x_nn = ca.vertcat(zeta1, zeta2, ca.cos(s["q"]), ca.sin(s["q"]), s["dq"],
                      ca.sign(s["dq"]), s["rf"], e_rf, 1)
    W, V = nn.unpack(weights)
    f_hat, _ = nn.forward(W, V, x_nn)
    z_norm = ca.sqrt(ca.sumsqr(W) + ca.sumsqr(V))
    kz_gain = P["Kz"] * (z_norm + P["Zm"])                                   # eq (20)
    kz_gain = ca.if_else(literal, kz_gain, ca.fmin(kz_gain, ca.fmax(P["kd_max"] - kv, 0)))
    v = -kz_gain * r

    # eq (21): magnitude |Z| |RF| (literal) or |Z| eRF (default), per-axis direction
    direction = ca.if_else(literal, dir_latched, unit_direction(grad))
    d_look = ca.vertcat(direction[0] / ca.cos(look[1]), direction[1])
    d_joint = ca.mtimes(look_to_joint_jacobian(look, s["attitude"]), d_look)
    # sqrt(rf_max eRF) grows linearly with the distance to a (locally Gaussian) peak,
    # so the push is proportional to the distance: no push-through, no dead zone
    gain_level = ca.if_else(literal, P["K_rf"] * ca.fabs(s["rf"]),
                            P["K_rf_scaled"] * ca.sqrt(P["rf_max"] * ca.fmax(e_rf_mean, 0)))
    settle = PUSH_DELAY * P["scan_tau"]
    ramp = ca.if_else(literal, 1, ca.fmin(ca.fmax((age - settle) / settle, 0), 1))
    v_rf = -z_norm * gain_level * d_joint * beacon_on * ramp

    tau = saturate(f_hat + kv * r - v - v_rf + s["tau_ext"], P["tau_max"])   # eq (17)

    dW, dV = nn.weight_derivatives(W, V, x_nn, r, ca.if_else(literal, s["rf"], e_rf), P)
    d_weights = nn.pack(dW, dV) * (P["adapt"] > 0.5)
    d_mean, d_grad = demodulator_derivatives(t, s["rf"], rf_mean, grad,
                                             P["scan_frequency"], P["scan_tau"])
    d_grad = d_grad * scanning
    # hand the reference over to where the antenna points (default variant only)
    seen = actual_look(s["q"], s["attitude"])
    d_look_ref = (P["handover_rate"] * beacon_on * (1 - literal)
                  * ca.vertcat(wrap_angle(seen[0] - look_cmd[0]), seen[1] - look_cmd[1]))
    dx = ca.vertcat(d_weights, d_mean, d_grad, d_look_ref, ca.DM.zeros(2), 1, 0)
    tx_ok = transmit_conditions(s["rf"], e, P)
    outputs = ca.vertcat(tau, qd, transmit_enable(tx_ok, x[_I_TX], P), ca.norm_2(r), z_norm,
                         -v_rf[0], -v_rf[2], direction, look)
    return outputs, dx, grad, tx_ok


def nn_controller_block() -> Block:
    """Build the ``NnController`` block."""
    t, h, x, u, p, P = controller_symbols(N_STATE, NN_CONTROLLER)
    outputs, dx, grad, tx_ok = _laws(t, x, u, P)

    # forward Euler; the literal variant latches sign(grad) when the step track ends
    x_next = x + h * dx
    age = x[_I_AGE]  # time since initialisation: the start time need not be 0
    crossing = ca.logic_and(age < P["direction_time"], age + h >= P["direction_time"])
    latched = ca.if_else(crossing, ca.sign(grad), x[_I_DIR])
    x_next = ca.vertcat(x_next[0:_I_DIR.start], latched, x_next[_I_AGE],
                        transmit_held_next(tx_ok, x[_I_TX], h, P))

    w0 = nn.initial_weights()
    x0 = ca.vertcat(ca.DM(w0), u[6], ca.DM.zeros(2), P["ref_az"], P["ref_el"], ca.DM.zeros(4))

    states = tuple(Variable(f"x{i}", "1", "Internal state (weights, scan, reference).")
                   for i in range(N_STATE))
    return Block(
        name="NnController",
        description=("The paper's two-layer neural-network controller on a filtered "
                     "computed-torque loop with robustifying and RF robustifying signals "
                     "(eqs 8-22), with step track / conical scan for the RF direction."),
        parameters=NN_CONTROLLER, inputs=CONTROLLER_INPUTS,
        outputs=torque_outputs() + (TX_ENABLE,) + _DIAGNOSTICS, states=states,
        init=ca.Function("init", [t, u, p], [x0], ["t", "u", "p"], ["x0"]),
        step=ca.Function("step", [t, x, u, p, h], [x_next], ["t", "x", "u", "p", "h"],
                         ["x_next"]),
        output=ca.Function("output", [t, x, u, p], [outputs], ["t", "x", "u", "p"], ["y"]),
        max_step=MAX_STEP,
    )
