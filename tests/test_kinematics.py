"""Kinematics against the paper's equations and a hand-rolled numpy DH product."""

import numpy as np
import pytest

from models import kinematics as kin

DEG = np.pi / 180
rng = np.random.default_rng(20240601)


def dh_numpy(theta, d, a, alpha):
    """Standard DH, written out independently of models.kinematics."""
    ct, st, ca_, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca_, st * sa, a * ct],
                     [st, ct * ca_, -ct * sa, a * st],
                     [0, sa, ca_, d],
                     [0, 0, 0, 1.0]])


def fk_numpy(q, pol=0.0, l1=0.15, l2=0.10, beta=30 * DEG):
    Tn0 = np.array([[0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])  # eq (2)
    T4t = np.array([[0, 0, 1, 0], [0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1.0]])  # eq (3)
    rows = [(q[0], -l1, 0, 90 * DEG - beta),        # Table I
            (q[1] + 90 * DEG, 0, 0, 90 * DEG),
            (-q[2] + beta, 0, 0, -90 * DEG),
            (-pol, -l2, 0, 0)]
    T = Tn0
    for r in rows:
        T = T @ dh_numpy(*r)
    return T @ T4t


def random_poses(n):
    return np.column_stack([rng.uniform(-np.pi, np.pi, n), rng.uniform(-30, 30, n) * DEG,
                            rng.uniform(-20, 110, n) * DEG, rng.uniform(-80, 80, n) * DEG])


def test_forward_kinematics_equals_numpy_dh_product():
    for q in random_poses(50):
        T = np.array(kin.forward_kinematics(q[:3], q[3], 0.15, 0.10))
        np.testing.assert_allclose(T, fk_numpy(q[:3], q[3]), atol=1e-14)


def test_rotation_is_orthonormal():
    for q in random_poses(20):
        R = kin.forward_kinematics_np(q[:3], q[3])[:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)


def test_paper_max_signal_pose_points_at_160_6_and_40_7():
    q = np.array([160.6, 0.0, 40.7]) * DEG
    az, el = kin.direction_az_el(kin.boresight_ned_np(q))
    assert float(az) / DEG == pytest.approx(160.6, abs=1e-12)
    assert float(el) / DEG == pytest.approx(40.7, abs=1e-12)


@pytest.mark.parametrize("i", range(30))
def test_equivalent_az_el_equals_joint_angles_when_canted_level_is_zero(i):
    az, el = rng.uniform(-179, 179) * DEG, rng.uniform(-10, 89) * DEG
    np.testing.assert_allclose(kin.equivalent_az_el_np([az, 0.0, el]), [az, el], atol=1e-12)


def test_inverse_kinematics_round_trips_forward_kinematics():
    """IK(FK(q)) = q for cl = 0 over the working range (negative root of eq 4)."""
    poses = random_poses(200)
    poses[:, 1] = 0.0
    poses[:, 2] = rng.uniform(-20, 89.5, len(poses)) * DEG
    for q in poses:
        R = fk_numpy(q[:3], q[3])[:3, :3]
        q_az, q_el, q_pol = kin.inverse_kinematics_np(R)
        assert np.angle(np.exp(1j * (q_az - q[0]))) == pytest.approx(0, abs=1e-10)
        assert q_el == pytest.approx(q[2], abs=1e-9)
        assert q_pol == pytest.approx(q[3], abs=1e-9)


def test_inverse_kinematics_uses_paper_constants():
    """Eq (4) with a = 0.866, b = 0.5 as printed gives the same elevation to 1e-4 rad."""
    q = np.array([160.6, 0.0, 40.7]) * DEG
    R = fk_numpy(q)[:3, :3]
    a, b, c = 0.866, 0.5, -R[2, 0]
    th3 = np.arctan2(a, b) + np.arctan2(-np.sqrt(a * a + b * b - c * c), c) + 30 * DEG
    assert kin.inverse_kinematics_np(R)[1] == pytest.approx(th3, abs=1e-4)
    assert th3 / DEG == pytest.approx(40.7, abs=0.01)


def test_vehicle_attitude_rotates_the_base():
    q = random_poses(10)[:, :3]
    for qi in q:
        att = rng.uniform(-0.3, 0.3, 3)
        r, p, y = att
        Rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
        Ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
        Rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
        expect = Rz @ Ry @ Rx @ fk_numpy(qi)[:3, 0]
        np.testing.assert_allclose(kin.boresight_ned_np(qi, att), expect, atol=1e-14)


def test_yaw_adds_to_azimuth_and_pitch_to_elevation_at_zero_azimuth():
    q = np.array([20.0, 0.0, 30.0]) * DEG
    az, el = kin.direction_az_el(kin.boresight_ned_np(q, [0, 0, 15 * DEG]))
    assert (float(az) / DEG, float(el) / DEG) == pytest.approx((35.0, 30.0), abs=1e-12)
    q = np.array([0.0, 0.0, 30.0]) * DEG
    _, el = kin.direction_az_el(kin.boresight_ned_np(q, [0, 10 * DEG, 0]))
    assert float(el) / DEG == pytest.approx(40.0, abs=1e-12)


def test_angle_between_is_accurate_at_small_angles():
    for delta in (1e-9, 1e-6, 0.2 * DEG, 5 * DEG):
        u = np.array(kin.unit_vector(1.0, 0.5)).ravel()
        v = np.array(kin.unit_vector(1.0, 0.5 + delta)).ravel()
        assert float(kin.angle_between(u, v)) == pytest.approx(delta, rel=1e-9)


def test_euler_rate_matrix_against_finite_difference_of_rotation():
    """w_body from E(roll, pitch) equals vee(R^T dR/dt) of the ZYX rotation."""
    e0, de = rng.uniform(-0.5, 0.5, 3), rng.uniform(-1, 1, 3)
    eps = 1e-6
    Rp = np.array(kin.rotation_nb(*(e0 + eps * de)))
    Rm = np.array(kin.rotation_nb(*(e0 - eps * de)))
    R = np.array(kin.rotation_nb(*e0))
    S = R.T @ (Rp - Rm) / (2 * eps)
    w_fd = np.array([S[2, 1], S[0, 2], S[1, 0]])
    w = np.array(kin.euler_rates_to_body(e0)) @ de
    np.testing.assert_allclose(w, w_fd, atol=1e-8)
