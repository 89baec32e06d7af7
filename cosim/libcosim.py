"""The same bound system under libcosim (``libcosimpy``): the independent reference master.

Used by the tests (results must agree with :class:`cosim.master.Master` in Jacobi
mode) and by ``benchmarks/master.py`` (speed ratio). libcosim's fixed-step
algorithm steps every FMU on the inputs of the start of the step and then
transfers the outputs, i.e. Jacobi. It keeps time in integer nanoseconds, so
steps must be whole nanoseconds. libcosimpy needs the system's ``libtbb12``.
"""

from __future__ import annotations

import tempfile
import time

from pathlib import Path

import numpy as np

from .system import System

__all__ = ["available", "run_libcosim"]


def _samples(obs, slave: int, vr: int, count: int) -> np.ndarray:
    """Real samples 0..count-1 of a time-series observer.

    Called through the C API because libcosimpy's ``time_series_real_samples``
    trims its result by counting zero step numbers, which drops the sample of
    step 0 and so the last one.
    """
    from ctypes import POINTER, c_double, c_int, c_int64, c_size_t, c_uint32

    from libcosimpy._internal import libcosimc, wrap_function
    from libcosimpy.CosimObserver import CosimObserver
    f = wrap_function(lib=libcosimc(), funcname="cosim_observer_slave_get_real_samples",
                      restype=c_int64,
                      argtypes=[POINTER(CosimObserver), c_int, c_uint32, c_int64, c_size_t,
                                c_double * count, c_int64 * count, c_int64 * count])
    values, steps, times = (c_double * count)(), (c_int64 * count)(), (c_int64 * count)()
    got = f(obs._CosimObserver__ptr, slave, vr, 0, count, values, steps, times)
    if got != count:
        raise RuntimeError(f"libcosim returned {got} of {count} samples")
    return np.frombuffer(values, dtype=np.float64).copy()


def available() -> str | None:
    """None when libcosimpy imports, else the reason it does not."""
    try:
        from libcosimpy.CosimExecution import CosimExecution  # noqa: F401
    except Exception as e:  # noqa: BLE001 - OSError for a missing libtbb, ImportError
        return f"libcosimpy unavailable: {type(e).__name__}: {e}"
    return None


def run_libcosim(system: System, record: bool = True):
    """Run ``system`` (algorithm ignored: libcosim is Jacobi) under libcosim.

    Parameters
    ----------
    system : System
        Start time must be 0; no delayed connections, rates, or non-Real
        connections (libcosim has no such notions here).
    record : bool
        Record ``system.record`` every step (time-series observer); False for
        timing runs.

    Returns
    -------
    (pandas.DataFrame or None, float)
        Table like the master's (same recording interval) and the wall time of
        ``simulate_until`` alone.
    """
    import pandas as pd
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)  # its default debug output floods stderr

    ex = system.experiment
    if ex.start != 0.0:
        raise ValueError("libcosim reference runs start at t = 0")
    step_ns = round(ex.step * 1e9)
    if abs(step_ns - ex.step * 1e9) > 1e-6:
        raise ValueError("libcosim needs a step of whole nanoseconds")
    nsteps = round((ex.stop - ex.start) / ex.step)
    exe = CosimExecution.from_step_size(step_ns)
    index, slaves = {}, []
    # libcosim loads from files: give it the archives as bound, like the master
    snapshot = tempfile.TemporaryDirectory(prefix="cosim-libcosim-")
    for name in system.order:
        comp = system.components[name]
        if comp.rate != 1:
            raise ValueError("rates are not mapped to libcosim here")
        path = comp.path
        if comp.archive:
            path = Path(snapshot.name) / f"{name}.fmu"
            path.write_bytes(comp.archive)
        slave = CosimLocalSlave(fmu_path=str(path), instance_name=name)
        slaves.append(slave)
        index[name] = exe.add_local_slave(slave)
        for vname, value in comp.values.items():
            v = comp.variable(vname)
            if v.type == "Real":
                exe.real_initial_value(index[name], v.valueReference, float(value))
            elif v.type in ("Integer", "Enumeration"):
                exe.integer_initial_value(index[name], v.valueReference, int(value))
            elif v.type == "Boolean":
                exe.boolean_initial_value(index[name], v.valueReference, bool(value))
            else:
                exe.string_initial_value(index[name], v.valueReference, str(value))
    for c in system.connections:
        if c.delay or c.type != "Real":
            raise ValueError(f"{c}: only undelayed Real connections are mapped to libcosim")
        exe.connect_real_variables(index[c.src], c.src_var.valueReference,
                                   index[c.dst], c.dst_var.valueReference)
    obs = None
    if record:
        obs = CosimObserver.create_time_series(buffer_size=nsteps + 2)
        exe.add_observer(obs)
        for cname, v in system.record:
            obs.start_time_series(index[cname], v.valueReference, CosimVariableType.REAL)
    t0 = time.perf_counter()
    ok = exe.simulate_until(nsteps * step_ns)
    wall = time.perf_counter() - t0
    snapshot.cleanup()
    if not ok:
        raise RuntimeError("libcosim simulate_until failed")
    if not record:
        return None, wall
    cols = {"time": np.arange(nsteps + 1) * step_ns * 1e-9}
    for cname, v in system.record:
        cols[f"{cname}.{v.name}"] = _samples(obs, index[cname], v.valueReference, nsteps + 1)
    df = pd.DataFrame(cols)
    every = system.record_every
    return df.iloc[::every].reset_index(drop=True), wall
