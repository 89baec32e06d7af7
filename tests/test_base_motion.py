"""Base motion: the paper's q_N and rates consistent with the Euler angles."""

import numpy as np
import pytest

from models import kinematics as kin
from models.base_motion import base_motion_block

DEG = np.pi / 180


@pytest.fixture(scope="module")
def block():
    return base_motion_block()


def out(block, t, p=None):
    p = block.default_parameters() if p is None else p
    return block.outputs_at(t, [], [], p)


def test_default_is_the_paper_disturbance(block):
    for t in (0.0, 0.7, 3.3, 9.9):
        y = out(block, t)
        np.testing.assert_allclose(y[:3], np.array([6 * np.sin(0.63 * t), 5 * np.sin(0.75 * t),
                                                    3 * np.sin(0.63 * t)]) * DEG, atol=1e-15)


def test_body_rates_match_rotation_derivative(block):
    """skew(w) = R^T dR/dt of the attitude itself, by central differences."""
    eps = 1e-6
    for t in np.linspace(0.1, 9.0, 12):
        y = out(block, t)
        Rp = np.array(kin.rotation_nb(*out(block, t + eps)[:3]))
        Rm = np.array(kin.rotation_nb(*out(block, t - eps)[:3]))
        S = np.array(kin.rotation_nb(*y[:3])).T @ (Rp - Rm) / (2 * eps)
        np.testing.assert_allclose(y[3:6], [S[2, 1], S[0, 2], S[1, 0]], atol=1e-9)


def test_angular_acceleration_is_derivative_of_rates(block):
    eps = 1e-5
    for t in np.linspace(0.1, 9.0, 12):
        dw_fd = (out(block, t + eps)[3:6] - out(block, t - eps)[3:6]) / (2 * eps)
        np.testing.assert_allclose(out(block, t)[6:9], dw_fd, atol=1e-9)


def test_heading_offsets_yaw_only(block):
    p = block.parameter_vector(heading=90 * DEG)
    y0, y1 = out(block, 1.2), out(block, 1.2, p)
    assert y1[2] - y0[2] == pytest.approx(90 * DEG, abs=1e-15)
    np.testing.assert_allclose(y1[[0, 1, 3, 4, 5]], y0[[0, 1, 3, 4, 5]], atol=1e-15)
