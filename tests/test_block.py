"""The Block abstraction: sub-stepping rule, metadata checks, structural feedthrough."""

import casadi as ca
import numpy as np
import pytest

from models.block import Block, Variable, substeps
from models.catalog import BLOCKS, get_block
from tests.toy_blocks import first_order_lag, gain


@pytest.mark.parametrize("H,max_step,n", [(1e-3, 1e-3, 1), (3e-3, 1e-3, 3), (0.1, 1e-3, 100),
                                          (2.5e-3, 1e-3, 3), (1e-4, 1e-3, 1),
                                          (0.3, 0.1, 3), (0.7, 0.1, 7)])
def test_substep_count(H, max_step, n):
    assert substeps(H, max_step) == n


def test_do_step_of_lag_is_exact():
    b = first_order_lag()
    p = [0.5, 2.0, 0.0]
    x = b.do_step(0.0, [0.0], [1.0], p, 0.3)
    assert x[0] == pytest.approx(2.0 * (1 - np.exp(-0.3 / 0.5)), rel=1e-14)


def test_variable_rejects_start_outside_range_and_bad_names():
    with pytest.raises(ValueError, match="outside"):
        Variable("k", "1", "gain", 5.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="identifier"):
        Variable("a.b", "1", "dotted")
    v = Variable("k", "1", "gain", 0.5, 0.0, 1.0)
    assert v.in_range(1.0) and not v.in_range(1.01) and not v.in_range(float("nan"))


def test_block_checks_function_shapes():
    good = first_order_lag()
    with pytest.raises(ValueError, match="output"):
        Block(**{**{f: getattr(good, f) for f in ("name", "description", "parameters", "inputs",
                                                  "states", "init", "step", "output",
                                                  "max_step")},
                 "outputs": good.outputs * 2})


def test_feedthrough_read_from_jacobian_sparsity():
    assert gain().feedthrough() == {"y": ["u"]}
    assert first_order_lag().feedthrough() == {"y": []}


def test_catalog_blocks_build_and_unknown_name_is_named():
    for name in BLOCKS:
        assert get_block(name).name == name
    with pytest.raises(KeyError, match="SotmGimbal"):
        get_block("NoSuchBlock")


def test_every_parameter_has_unit_description_and_range():
    for name in BLOCKS:
        for v in get_block(name).parameters:
            assert v.unit and v.description and v.min is not None and v.max is not None, v
