"""FMU state: get/set and serialize/deserialize round trips are bit-exact; instances
are independent."""

import ctypes

import numpy as np
import pytest

from fmus.layout import STATE_PREFIX
from fmus.slave import Unpacked, random_inputs


def _run(s, block, t, inputs_seq):
    """Step through ``inputs_seq`` from ``t``; outputs and states after each step, as bytes."""
    names = [y.name for y in block.outputs] + [STATE_PREFIX + x.name for x in block.states]
    H = 2.5 * block.max_step
    rows = []
    for u in inputs_seq:
        if len(u):
            assert s.set_real([v.name for v in block.inputs], u) == 0
        assert s.do_step(t, H) == 0, s.messages
        t += H
        rows.append(s.get_real(names + ["time"]))
    return np.array(rows).tobytes()


def _started(fmu, block, rng, name="a", t0=0.0):
    s = fmu.slave(name)
    assert s.initialize(t0) == 0, s.messages
    _run(s, block, t0, [random_inputs(block, rng) for _ in range(10)])
    return s, t0 + 10 * 2.5 * block.max_step


def test_get_set_state_rollback_is_bit_exact(fmu_name, fmu_blocks, built_fmus):
    block = fmu_blocks[fmu_name]
    rng = np.random.default_rng(7)
    seq = [random_inputs(block, rng) for _ in range(25)]
    with Unpacked(built_fmus[fmu_name]) as fmu:
        s, t = _started(fmu, block, rng)
        state = s.get_state()
        first = _run(s, block, t, seq)
        assert s.set_state(state) == 0
        again = _run(s, block, t, seq)
        assert again == first
        # a reused FMU state buffer is overwritten in place
        assert s.call("GetFMUstate", ctypes.byref(state)) == 0
        assert s.set_state(state) == 0
        assert s.get_real(["time"])[0] == pytest.approx(t + 25 * 2.5 * block.max_step)
        assert s.free_state(state) == 0 and not state
        s.free()


def test_serialized_state_restores_in_another_instance(fmu_name, fmu_blocks, built_fmus):
    block = fmu_blocks[fmu_name]
    rng = np.random.default_rng(8)
    seq = [random_inputs(block, rng) for _ in range(25)]
    with Unpacked(built_fmus[fmu_name]) as fmu:
        s, t = _started(fmu, block, rng)
        state = s.get_state()
        blob = s.serialize(state)
        first = _run(s, block, t, seq)

        other = fmu.slave("b")  # fresh, not even initialised
        status, restored = other.deserialize(blob)
        assert status == 0, other.messages
        assert other.serialize(restored) == blob
        assert other.set_state(restored) == 0
        assert _run(other, block, t, seq) == first
        for inst, st in ((s, state), (other, restored)):
            inst.free_state(st)
            inst.free()


def test_corrupt_or_foreign_state_is_refused(built_fmus, fmu_blocks):
    with Unpacked(built_fmus["FirstOrderLag"]) as lag, Unpacked(built_fmus["Gain"]) as gain:
        a = lag.slave()
        assert a.initialize(0.0, u=1.0) == 0
        st = a.get_state()
        blob = a.serialize(st)
        a.free_state(st)

        bad_magic = b"X" + blob[1:]
        status, _ = a.deserialize(bad_magic)
        assert status == 3 and "magic" in a.last_error()
        status, _ = a.deserialize(blob[:-8])
        assert status == 3 and "bytes" in a.last_error()

        g = gain.slave()
        status, _ = g.deserialize(blob)
        assert status == 3 and "another model" in g.last_error()
        a.free(); g.free()


def _perturbed(block):
    """Real parameters moved up by 0.1 (|start| + 1), staying below max."""
    p = {}
    for v in block.parameters:
        if v.type == "Real":
            room = abs(v.start) + 1.0 if v.max is None else min(v.max - v.start, abs(v.start) + 1.0)
            p[v.name] = v.start + 0.1 * room
    return p


def test_instances_are_independent(fmu_name, fmu_blocks, built_fmus):
    """Two instances (other parameters, other start time) stepped interleaved each
    follow their own Python reference."""
    block = fmu_blocks[fmu_name]
    rng = np.random.default_rng(9)
    outputs = [y.name for y in block.outputs]
    inputs = [u.name for u in block.inputs]
    H = 1.5 * block.max_step
    with Unpacked(built_fmus[fmu_name]) as fmu:
        runs = []
        for name, t0, params in (("one", 0.0, {}), ("two", 0.7, _perturbed(block))):
            s = fmu.slave(name)
            assert s.initialize(t0, **params) == 0, s.messages
            p = block.parameter_vector(**params)
            x = block.initial_state(t0, block.default_inputs(), p)
            runs.append([s, t0, x, p])
        differ = False
        for _ in range(40):
            ys = []
            for run in runs:
                s, t, x, p = run
                u = random_inputs(block, rng)
                if inputs:
                    assert s.set_real(inputs, u) == 0
                assert s.do_step(t, H) == 0
                x = block.do_step(t, x, u, p, H)
                t += H
                y = s.get_real(outputs)
                np.testing.assert_allclose(y, block.outputs_at(t, x, u, p), rtol=1e-12,
                                           atol=1e-13)
                run[1], run[2] = t, x
                ys.append(y)
            differ |= not np.array_equal(ys[0], ys[1])
        assert differ, "the two instances never differed: the test shows nothing"
        for s, *_ in runs:
            s.free()
