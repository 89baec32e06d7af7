"""Conical scan: a small circle around the look direction and its demodulation.

The look direction is moved on a circle of radius ``a`` (cross-elevation
``a cos(w t)``, elevation ``a sin(w t)``). Near the peak the beacon level is
``RF ~ RF0 + a (g_xel cos(w t) + g_el sin(w t))``, so multiplying the high-passed level
by ``cos`` and ``sin`` and low-passing recovers the gradient direction ``(g_xel, g_el)``.
This is the step track's job in the paper (finding which way each axis must move),
done continuously.
"""

from __future__ import annotations

import casadi as ca

__all__ = ["scan_offset", "demodulator_derivatives", "unit_direction"]

_DIRECTION_FLOOR = 1e-9  # keeps the unit vector finite where the gradient vanishes


def scan_offset(t, radius, frequency, el):
    """Look-direction offset ``(d_az, d_el)`` [rad] of the scan at time ``t``."""
    phase = frequency * t
    return ca.vertcat(radius * ca.cos(phase) / ca.cos(el), radius * ca.sin(phase))


def demodulator_derivatives(t, rf, mean, grad, frequency, tau):
    """Derivatives of the level mean (high-pass) and the demodulated gradient.

    ``mean`` follows the level with time constant ``tau / 2``; ``grad`` low-passes
    ``2 (rf - mean) (cos, sin)`` with time constant ``tau``. The high-pass ``rf - mean``
    leads the scan by ``atan(1 / (w tau / 2))`` (39 deg at 25 rad/s and 0.1 s); the
    references are advanced by as much, or the direction would come out rotated.
    """
    lead = ca.atan2(1.0, frequency * tau / 2)
    phase = frequency * t + lead
    ac = rf - mean
    dmean = 2.0 * ac / tau
    dgrad = (2.0 * ac * ca.vertcat(ca.cos(phase), ca.sin(phase)) - grad) / tau
    return dmean, dgrad


def unit_direction(grad):
    """``grad / |grad|``, finite at zero."""
    return grad / ca.sqrt(ca.sumsqr(grad) + _DIRECTION_FLOOR ** 2)
