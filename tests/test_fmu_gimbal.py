"""SotmGimbal FMU: the boresight and equivalent az/el outputs against models.kinematics
and against a hand-written NED geometry check."""

import numpy as np
import pytest

from fmus.slave import Unpacked
from models import kinematics as kin

N_POSES = 40


def _rot_zyx(roll, pitch, yaw):
    """Body -> NED, R = Rz(yaw) Ry(pitch) Rx(roll), written out independently."""
    cr, sr, cp, sp, cy, sy = (np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch),
                              np.cos(yaw), np.sin(yaw))
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return Rz @ Ry @ Rx


def _poses(block, rng):
    rng_of = {v.name: (v.min, v.max) for v in block.parameters}
    for _ in range(N_POSES):
        q = np.array([rng.uniform(*rng_of[f"q0_{j}"]) for j in ("az", "cl", "el")])
        att = rng.uniform([-0.5, -0.5, -np.pi], [0.5, 0.5, np.pi])
        yield q, att


OUT = ["q_az", "q_cl", "q_el", "los_n", "los_e", "los_d", "az_eq", "el_eq"]


def test_outputs_equal_models_kinematics(fmu_blocks, built_fmus):
    block = fmu_blocks["SotmGimbal"]
    rng = np.random.default_rng(42)
    with Unpacked(built_fmus["SotmGimbal"]) as fmu:
        for q, att in _poses(block, rng):
            s = fmu.slave()
            assert s.initialize(0.0, q0_az=q[0], q0_cl=q[1], q0_el=q[2], roll=att[0],
                                pitch=att[1], yaw=att[2]) == 0, s.messages
            y = dict(zip(OUT, s.get_real(OUT)))
            np.testing.assert_array_equal([y["q_az"], y["q_cl"], y["q_el"]], q)
            los = np.array([y["los_n"], y["los_e"], y["los_d"]])
            np.testing.assert_allclose(los, kin.boresight_ned_np(q, att), rtol=0, atol=1e-14)
            np.testing.assert_allclose([y["az_eq"], y["el_eq"]], kin.equivalent_az_el_np(q),
                                       rtol=0, atol=1e-14)
            # independent geometry: the vehicle rotates the joints-only boresight
            b = np.array([np.cos(y["el_eq"]) * np.cos(y["az_eq"]),
                          np.cos(y["el_eq"]) * np.sin(y["az_eq"]), -np.sin(y["el_eq"])])
            np.testing.assert_allclose(los, _rot_zyx(*att) @ b, rtol=0, atol=1e-13)
            assert np.linalg.norm(los) == pytest.approx(1.0, abs=1e-14)
            s.free()


def test_level_vehicle_zero_cant_looks_at_q_az_q_el(built_fmus):
    """With q_cl = 0 and a level vehicle the boresight is (q_az, q_el) in NED."""
    rng = np.random.default_rng(43)
    with Unpacked(built_fmus["SotmGimbal"]) as fmu:
        for _ in range(N_POSES):
            az, el = rng.uniform(-np.pi, np.pi), rng.uniform(-0.5, 2.0)
            s = fmu.slave()
            assert s.initialize(0.0, q0_az=az, q0_cl=0.0, q0_el=el) == 0
            los = s.get_real(["los_n", "los_e", "los_d"])
            expect = [np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), -np.sin(el)]
            np.testing.assert_allclose(los, expect, rtol=0, atol=1e-13)
            s.free()


def test_moving_gimbal_keeps_kinematic_outputs_consistent(fmu_blocks, built_fmus):
    """After steps under torque and vehicle motion, los and az/el_eq follow the FMU's q."""
    block = fmu_blocks["SotmGimbal"]
    rng = np.random.default_rng(44)
    inputs = [u.name for u in block.inputs]
    with Unpacked(built_fmus["SotmGimbal"]) as fmu:
        s = fmu.slave()
        assert s.initialize(0.0) == 0
        q_start = s.get_real(OUT[:3])
        t, H = 0.0, 0.01
        for _ in range(100):
            u = np.concatenate([rng.uniform(-2, 2, 3), rng.uniform(-0.3, 0.3, 3),
                                rng.uniform(-0.5, 0.5, 3), rng.uniform(-1, 1, 3)])
            assert s.set_real(inputs, u) == 0
            assert s.do_step(t, H) == 0
            t += H
            y = dict(zip(OUT, s.get_real(OUT)))
            q = np.array([y["q_az"], y["q_cl"], y["q_el"]])
            np.testing.assert_allclose([y["los_n"], y["los_e"], y["los_d"]],
                                       kin.boresight_ned_np(q, u[3:6]), rtol=0, atol=1e-14)
            np.testing.assert_allclose([y["az_eq"], y["el_eq"]], kin.equivalent_az_el_np(q),
                                       rtol=0, atol=1e-14)
        assert np.linalg.norm(q - q_start) > 1e-3  # it moved
        s.free()
