"""Each FMU's C equals its Block evaluated in Python (CasADi), step by step.

A random trajectory (fixed seed) with piecewise-constant random inputs and
communication steps from 0.4 to 3 times ``max_step``, so sub-stepping is exercised,
compared to ``Block.do_step`` / ``Block.outputs_at`` to 1e-12 relative.
"""

import numpy as np
import pytest

from fmus.layout import STATE_PREFIX
from fmus.slave import Unpacked, random_inputs
from models.block import substeps

RTOL, ATOL = 1e-12, 1e-13
N_STEPS = 300
H_FACTORS = (0.4, 1.0, 2.5, 3.0, 1.0 + 1e-12, 7.0)


def _names(block):
    return ([u.name for u in block.inputs], [y.name for y in block.outputs],
            [STATE_PREFIX + x.name for x in block.states])


def test_matches_python_reference(fmu_name, fmu_blocks, built_fmus):
    block = fmu_blocks[fmu_name]
    inputs, outputs, states = _names(block)
    rng = np.random.default_rng(20261213)
    p = block.default_parameters()
    t = 0.25
    u = random_inputs(block, rng)
    with Unpacked(built_fmus[fmu_name]) as fmu:
        s = fmu.slave()
        assert s.call("SetupExperiment", 0, 0.0, t, 0, 0.0) == 0
        assert s.call("EnterInitializationMode") == 0
        if inputs:
            assert s.set_real(inputs, u) == 0
        assert s.call("ExitInitializationMode") == 0, s.messages

        x = block.initial_state(t, u, p)
        # outputs valid right after initialisation
        np.testing.assert_allclose(s.get_real(outputs), block.outputs_at(t, x, u, p),
                                   rtol=RTOL, atol=ATOL)
        n_sub = 0
        for k in range(N_STEPS):
            H = H_FACTORS[k % len(H_FACTORS)] * block.max_step
            u = random_inputs(block, rng)
            if inputs:
                assert s.set_real(inputs, u) == 0
                # direct feedthrough shows before the step
                np.testing.assert_allclose(s.get_real(outputs), block.outputs_at(t, x, u, p),
                                           rtol=RTOL, atol=ATOL)
            assert s.do_step(t, H) == 0, s.messages
            x = block.do_step(t, x, u, p, H)
            t = t + H
            n_sub = max(n_sub, substeps(H, block.max_step))
            y_ref = block.outputs_at(t, x, u, p)
            np.testing.assert_allclose(s.get_real(outputs), y_ref, rtol=RTOL, atol=ATOL,
                                       err_msg=f"{fmu_name} step {k}")
            if states:
                np.testing.assert_allclose(s.get_real(states), x, rtol=RTOL, atol=ATOL)
        assert s.get_real(["time"])[0] == t
        assert n_sub == 7  # the trajectory did sub-step
        s.free()


def test_substep_count_is_the_python_rule(fmu_name, fmu_blocks, built_fmus):
    """A step of exactly k * max_step is k sub-steps, not k + 1 (ceil with tolerance)."""
    block = fmu_blocks[fmu_name]
    if not block.states:
        pytest.skip("no state: the sub-step count has no visible effect")
    inputs, _, states = _names(block)
    p = block.default_parameters()
    u = block.default_inputs() + 0.1
    with Unpacked(built_fmus[fmu_name]) as fmu:
        s = fmu.slave()
        assert s.initialize(0.0, **dict(zip(inputs, u))) == 0
        H = 3 * block.max_step
        x0 = s.get_real(states)
        assert s.do_step(0.0, H) == 0
        got = s.get_real(states)
        # against an explicit loop of exactly 3 steps of max_step/1 (not 4 of H/4)
        x = x0.copy()
        for i in range(3):
            x = np.asarray(block.step(i * block.max_step, x, u, p, block.max_step)).ravel()
        np.testing.assert_allclose(got, x, rtol=RTOL, atol=ATOL)
        s.free()


def test_gain_feedthrough_is_immediate(built_fmus):
    """Gain: y = k u right after setReal, without a step (lazy recompute)."""
    with Unpacked(built_fmus["Gain"]) as fmu:
        s = fmu.slave()
        assert s.initialize(0.0, k=-2.5, u=3.0) == 0
        assert s.get_real(["y"])[0] == -7.5
        assert s.set_real(["u"], [0.4]) == 0
        assert s.get_real(["y"])[0] == -2.5 * 0.4
        s.free()


def test_first_order_lag_closed_form(built_fmus):
    """An independent check of the whole chain: y(t) = k u (1 - exp(-t/T)) from y0 = 0."""
    with Unpacked(built_fmus["FirstOrderLag"]) as fmu:
        s = fmu.slave()
        assert s.initialize(0.0, T=2.0, k=3.0, u=0.5) == 0
        t = 0.0
        for H in (0.1, 0.75, 2.0, 3.3):
            assert s.do_step(t, H) == 0
            t += H
            y = s.get_real(["y"])[0]
            assert y == pytest.approx(1.5 * (1 - np.exp(-t / 2.0)), rel=1e-13)
        s.free()
