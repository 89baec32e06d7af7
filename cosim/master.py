"""The co-simulation master: fixed-step FMI 2.0 Co-Simulation on fmpy.

One :class:`Master` runs one bound :class:`~cosim.system.System`:

1. extract each FMU into its own folder (two instances of one FMU then load two
   copies of its library, so they cannot share globals and freeing one cannot
   unload the other), instantiate, ``fmi2SetupExperiment``;
2. set parameters and input start values, ``fmi2EnterInitializationMode``;
3. propagate connected values once in direct-feedthrough dependency order
   (``System.init_sequence``: an output is read only after every input it depends
   on has been set), ``fmi2ExitInitializationMode``, and propagate once more
   (FMUs that compute outputs only on exit are consistent too);
4. step at the fixed communication step ``h``:

   * **Gauss-Seidel** (default): components in ``System.order``; each sets its
     connected inputs from the latest outputs, steps, and publishes its outputs,
     so a component downstream sees its producers' values at the *end* of the
     step. A connection marked ``delay`` reads the value at the *start* of the
     step instead (a snapshot taken before anyone steps).
   * **Jacobi**: every component sets its inputs from the values at the start of
     the step and steps; then all outputs are read. This is what libcosim's
     fixed-step algorithm does.

   A component with ``rate = k`` steps every ``k`` base steps with step ``k h``;
   in between, its outputs hold.
5. record the chosen variables every ``record_every`` steps.

Speed: the step loop is Python source generated once per system (see
:func:`_generate_loop`): straight-line calls of the FMUs' ``fmi2SetReal``,
``fmi2DoStep``, ``fmi2GetReal`` through ctypes prototypes that take plain integer
addresses, one batched set and one batched get per component and step, values in
preallocated numpy buffers, no per-step allocation besides the float ``t``.
Outputs are written straight into one shared value buffer; an input block whose
sources are contiguous there is set from that address without copying, otherwise
one ``numpy.take`` gathers it.
"""

from __future__ import annotations

import collections
import ctypes
import os
import shutil
import tempfile
import time
from ctypes import CFUNCTYPE, byref, c_char_p, c_double, c_int, c_size_t, c_void_p
from dataclasses import dataclass, field

import numpy as np

from .errors import ScenarioError, SimulationError
from .system import TYPES, System

__all__ = ["Master", "RunResult"]

_GETSET = CFUNCTYPE(c_int, c_void_p, c_void_p, c_size_t, c_void_p)
_DOSTEP = CFUNCTYPE(c_int, c_void_p, c_double, c_double, c_int)
#: transport type -> (numpy dtype, get function, set function)
_TSPEC = {"Real": (np.float64, "fmi2GetReal", "fmi2SetReal"),
          "Integer": (np.int32, "fmi2GetInteger", "fmi2SetInteger"),
          "Boolean": (np.int32, "fmi2GetBoolean", "fmi2SetBoolean")}
_OK_STATUS = 1  # fmi2OK and fmi2Warning continue; discard, error, fatal, pending stop


@dataclass
class RunResult:
    """Outcome of one run.

    Attributes
    ----------
    name : str
        Case name.
    data : pandas.DataFrame
        Columns ``time`` and ``<component>.<variable>``; on failure, the rows
        recorded before it.
    status : {"ok", "failed"}
    error : str or None
        One-line description of the failure.
    steps : int
        Base communication steps completed.
    wall_s : float
        Wall time of initialisation and stepping.
    info : dict
        Scenario name, case, FMU paths and GUIDs, fmpy version, algorithm, step,
        recorded units, ``init_s`` (extract to first step) and ``loop_s`` (stepping).
    metrics : dict
        Filled by :func:`cosim.metrics.evaluate`.
    log : list of str
        Warnings and errors the FMUs logged.
    """

    name: str
    data: object
    status: str
    error: str | None
    steps: int
    wall_s: float
    info: dict = field(default_factory=dict)
    metrics: dict = field(default_factory=dict)
    log: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.status == "ok"


class _StepFailure(Exception):
    def __init__(self, comp: int, call: str, t: float, status: int, n: int):
        self.comp, self.call, self.t, self.status, self.n = comp, call, t, status, n


def _raw(fmu, fname: str, proto):
    """A ctypes prototype on the FMU's own symbol (void pointers: plain int addresses)."""
    return proto(ctypes.cast(getattr(fmu.dll, fname), c_void_p).value)


def _addr(a: np.ndarray) -> int:
    return a.ctypes.data


class Master:
    """Run one bound system.

    Parameters
    ----------
    system : System
        From :func:`cosim.system.bind`.
    wrap_call : callable, optional
        ``wrap_call(function, name) -> function`` applied to every raw FMI
        function used in the step loop (the benchmark times FMU calls with it).
    logging_on : bool
        Passed to ``fmi2Instantiate`` (FMU debug logging).
    """

    def __init__(self, system: System, wrap_call=None, logging_on: bool = False):
        self.system = system
        self.wrap_call = wrap_call
        self.logging_on = logging_on
        ex = system.experiment
        self.h = ex.step
        n = round((ex.stop - ex.start) / ex.step)
        if n < 1 or abs(n * ex.step - (ex.stop - ex.start)) > 1e-9 * max(1.0, abs(ex.stop)):
            raise ScenarioError(f"stop - start ({ex.stop - ex.start:g} s) must be a whole "
                                f"number of steps of {ex.step:g} s")
        for c in system.components.values():
            if n % c.rate:
                raise ScenarioError(f"{c.name}: {n} base steps are not a whole number of "
                                    f"its steps (rate {c.rate})")
        self.nsteps = n
        self.log = collections.deque(maxlen=200)
        self._fmus, self._dirs, self._callbacks = {}, [], None

    # -- lifecycle -------------------------------------------------------------------

    def run(self, progress=None, chunk: int | None = None) -> RunResult:
        """Initialise, step to the stop time, record; never raises on FMU failures.

        Parameters
        ----------
        progress : callable, optional
            ``progress(steps_done, steps_total)`` called between chunks of steps.
        chunk : int, optional
            Steps per chunk (default: about 1/200 of the run).

        Returns
        -------
        RunResult
            ``status == "failed"`` with the rows recorded so far when an FMU
            returned discard/error/fatal (the call, component and time in ``error``).
        """
        import fmpy
        import pandas as pd
        sys_, ex = self.system, self.system.experiment
        wall0 = time.perf_counter()
        done, status, error = 0, "ok", None
        info = {"scenario": sys_.scenario.name, "case": sys_.case.name,
                "algorithm": ex.algorithm, "step": self.h, "start": ex.start,
                "stop": ex.stop, "fmpy_version": fmpy.__version__,
                "fmus": {c.name: {"path": str(c.path), "guid": c.md.guid,
                                  "model": c.md.modelName, "rate": c.rate}
                         for c in sys_.components.values()},
                "units": {f"{c}.{v.name}": v.unit or (v.declaredType.unit if v.declaredType
                                                      else None) or ""
                          for c, v in sys_.record}}
        self._alloc_records()
        try:
            try:
                self._instantiate()
                self._initialise()
                loop = self._generate_loop()
                self._record_row(0, ex.start)
                chunk = chunk or max(1, self.nsteps // 200)
                loop0 = time.perf_counter()
                info["init_s"] = loop0 - wall0
                while done < self.nsteps:
                    n1 = min(self.nsteps, done + chunk)
                    loop(done, n1)
                    done = n1
                    if progress:
                        progress(done, self.nsteps)
                info["loop_s"] = time.perf_counter() - loop0
            except _StepFailure as f:
                done = f.n  # steps fully completed and recorded before the failure
                raise SimulationError(self._names[f.comp], f.call, f.t, f.status,
                                      self._last_message(self._names[f.comp])) from None
        except SimulationError as e:
            status, error = "failed", str(e)
        finally:
            self._free(terminate=status == "ok")
        rows = done // sys_.record_every + 1 if self._rows_written else 0
        data = pd.DataFrame(self._columns(rows))
        return RunResult(sys_.case.name, data, status, error, done,
                         time.perf_counter() - wall0, info, {}, list(self.log))

    def _instantiate(self):
        import fmpy
        from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE,
                               fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                               fmi2CallbackLoggerTYPE)
        from fmpy import calloc, free

        def logger(env, instance, status, category, message):
            if status >= 1 or self.logging_on:
                self.log.append(f"{(instance or b'?').decode(errors='replace')}: "
                                f"[{SimulationError.STATUS.get(status, 'info')}] "
                                f"{(message or b'').decode(errors='replace')}")

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            from fmpy.logging import addLoggerProxy  # formats the printf varargs in C
            addLoggerProxy(byref(cb))
        except Exception:  # noqa: BLE001 - without the proxy messages stay unformatted
            pass
        self._callbacks = (cb, logger)
        ex = self.system.experiment
        self._names = list(self.system.order)
        for name in self._names:
            comp = self.system.components[name]
            d = tempfile.mkdtemp(prefix=f"cosim-{name}-")
            self._dirs.append(d)
            fmpy.extract(str(comp.path), unzipdir=d)
            fmu = FMU2Slave(guid=comp.md.guid, unzipDirectory=d, instanceName=name,
                            modelIdentifier=comp.md.coSimulation.modelIdentifier)
            self._call(name, "fmi2Instantiate", ex.start,
                       lambda: fmu.instantiate(callbacks=cb, loggingOn=self.logging_on))
            self._fmus[name] = fmu
            self._call(name, "fmi2SetupExperiment", ex.start,
                       lambda: fmu.setupExperiment(startTime=ex.start, stopTime=ex.stop))

    def _call(self, name, call, t, fn):
        """Run a high-level fmpy call; FMI errors become SimulationError."""
        try:
            return fn()
        except Exception as e:  # fmpy raises FMICallException / plain Exception
            status = getattr(e, "status", 3)
            raise SimulationError(name, call, t, status,
                                  self._last_message(name) or str(e)) from None

    def _set(self, name, var, value, t):
        fmu = self._fmus[name]
        t_ = TYPES.get(var.type, var.type)
        setter = {"Real": fmu.setReal, "Integer": fmu.setInteger,
                  "Boolean": fmu.setBoolean, "String": fmu.setString}[t_]
        self._call(name, f"fmi2Set{t_} ({var.name})", t,
                   lambda: setter([var.valueReference], [value]))

    def _get(self, name, var, t):
        fmu = self._fmus[name]
        t_ = TYPES[var.type]
        getter = {"Real": fmu.getReal, "Integer": fmu.getInteger,
                  "Boolean": fmu.getBoolean}[t_]
        return self._call(name, f"fmi2Get{t_} ({var.name})", t,
                          lambda: getter([var.valueReference])[0])

    def _propagate(self, t):
        """One pass of ``init_sequence``: connected values consistent at ``t``."""
        values = {}
        for item in self.system.init_sequence:
            if item[0] == "get":
                _, comp, var = item
                values[(comp, var)] = self._get(comp, self.system.components[comp].variable(var), t)
            else:
                c = item[1]
                self._set(c.dst, c.dst_var, values[(c.src, c.src_var.name)], t)

    def _initialise(self):
        t0 = self.system.experiment.start
        for name in self._names:
            comp = self.system.components[name]
            for vname, value in comp.values.items():
                self._set(name, comp.variable(vname), value, t0)
        for name in self._names:
            self._call(name, "fmi2EnterInitializationMode", t0,
                       self._fmus[name].enterInitializationMode)
        self._propagate(t0)
        for name in self._names:
            self._call(name, "fmi2ExitInitializationMode", t0,
                       self._fmus[name].exitInitializationMode)
        self._propagate(t0)

    def _free(self, terminate: bool):
        for name, fmu in list(self._fmus.items()):
            try:  # after an error FMI 2.0 allows only fmi2FreeInstance
                if terminate:
                    fmu.terminate()
            except Exception:  # noqa: BLE001 - teardown must reach every FMU
                pass
            try:
                fmu.freeInstance()
            except Exception:  # noqa: BLE001
                pass
        self._fmus.clear()
        for d in self._dirs:
            shutil.rmtree(d, ignore_errors=True)
        self._dirs.clear()

    def _last_message(self, name: str) -> str:
        for line in reversed(self.log):
            if line.startswith(name + ":"):
                return line.split("] ", 1)[-1]
        return ""

    # -- recording -------------------------------------------------------------------

    def _alloc_records(self):
        sys_ = self.system
        rows = self.nsteps // sys_.record_every + 1
        self._rec = {}  # type -> (array rows x cols, [(comp, var)])
        for t_ in _TSPEC:
            cols = [(c, v) for c, v in sys_.record if TYPES[v.type] == t_]
            if cols:
                self._rec[t_] = (np.full((rows, len(cols)), 0, dtype=_TSPEC[t_][0]), cols)
        self._rows_written = False

    def _record_row(self, row, t):
        """Record row ``row`` through the high-level API (used for the start row)."""
        for t_, (arr, cols) in self._rec.items():
            for j, (c, v) in enumerate(cols):
                arr[row, j] = self._get(c, v, t)
        self._rows_written = True

    def _columns(self, rows: int) -> dict:
        ex = self.system.experiment
        every = self.system.record_every
        cols = {"time": ex.start + np.arange(rows) * every * self.h}
        for c, v in self.system.record:
            t_ = TYPES[v.type]
            arr, names = self._rec[t_]
            col = arr[:rows, names.index((c, v))]
            cols[f"{c}.{v.name}"] = col.astype(bool) if t_ == "Boolean" else col.copy()
        return cols

    # -- the step loop ---------------------------------------------------------------

    def _generate_loop(self):
        """Compile the step loop for this system; returns ``loop(n0, n1)``.

        Generated once per run: every constant (instance handle, VR array
        address, value address, step) is a local of the generated function, so
        the hot path is a straight sequence of ctypes calls and status checks.
        """
        sys_ = self.system
        gs = sys_.experiment.algorithm == "gauss-seidel"
        ns = {"take": np.take, "_fail": self._fail_hook, "T0": sys_.experiment.start,
              "H": self.h, "E": sys_.record_every}
        keep = []  # arrays whose addresses the loop uses

        def const(prefix, value):
            key = f"{prefix}{len(ns)}"
            ns[key] = value
            return key

        def wrap(f, name):
            return self.wrap_call(f, name) if self.wrap_call else f

        # shared value buffers: per type, every connected output once (live),
        # then the snapshot slots of delayed connections (Gauss-Seidel only)
        delayed = {}
        slot = {}
        nlive = {t_: 0 for t_ in _TSPEC}
        out_block = {}  # (comp, type) -> (vr array, first slot, count)
        for name in self._names:
            for t_ in _TSPEC:
                vs = sorted({c.src_var.valueReference: c.src_var for c in sys_.connections
                             if c.src == name and c.type == t_}.items())
                if vs:
                    out_block[(name, t_)] = (np.array([vr for vr, _ in vs], np.uint32),
                                             nlive[t_], len(vs))
                    for i, (_, v) in enumerate(vs):
                        slot[(name, v.name)] = nlive[t_] + i
                    nlive[t_] += len(vs)
        dsrc = {t_: [] for t_ in _TSPEC}
        for c in sys_.connections:
            if c.delay and gs and (c.src, c.src_var.name) not in delayed:
                delayed[(c.src, c.src_var.name)] = nlive[c.type] + len(dsrc[c.type])
                dsrc[c.type].append(slot[(c.src, c.src_var.name)])
        G = {t_: np.zeros(max(1, nlive[t_] + len(dsrc[t_])), _TSPEC[t_][0]) for t_ in _TSPEC}
        self._G = G
        lines = ["def loop(n0, n1):", "    for n in range(n0, n1):",
                 "        t = T0 + n * H"]
        for t_ in _TSPEC:  # snapshot for delayed connections, before anyone steps
            if dsrc[t_]:
                live = const("GL", G[t_][:nlive[t_]])
                dview = const("GD", G[t_][nlive[t_]:])
                idx = const("DI", np.array(dsrc[t_], np.intp))
                lines.append(f"        take({live}, {idx}, None, {dview}, 'wrap')")

        blocks = {}
        for k, name in enumerate(self._names):
            comp, fmu = sys_.components[name], self._fmus[name]
            inst = const("C", fmu.component)
            pre, step, post = [], [], []
            for t_ in _TSPEC:
                ins = [c for c in sys_.connections if c.dst == name and c.type == t_]
                if not ins:
                    continue
                src_slots = [delayed[(c.src, c.src_var.name)] if (c.delay and gs)
                             else slot[(c.src, c.src_var.name)] for c in ins]
                pairs = sorted(zip(src_slots, [c.dst_var.valueReference for c in ins]))
                slots = [s for s, _ in pairs]
                vr = np.array([v for _, v in pairs], np.uint32)
                keep.append(vr)
                setter = const("S", wrap(_raw(fmu, _TSPEC[t_][2], _GETSET), _TSPEC[t_][2]))
                if slots == list(range(slots[0], slots[0] + len(slots))):
                    addr = _addr(G[t_]) + slots[0] * G[t_].itemsize  # set straight from G
                else:
                    buf = np.zeros(len(slots), _TSPEC[t_][0])
                    keep.append(buf)
                    pre.append(f"take({const('G', G[t_])}, {const('I', np.array(slots, np.intp))},"
                               f" None, {const('B', buf)}, 'wrap')")
                    addr = _addr(buf)
                pre.append(f"s = {setter}({inst}, {_addr(vr)}, {len(slots)}, {addr})")
                pre.append(f"if s > {_OK_STATUS}: _fail({k}, '{_TSPEC[t_][2]}', t, s, n)")
            dostep = const("D", wrap(_raw(fmu, "fmi2DoStep", _DOSTEP), "fmi2DoStep"))
            hk = const("HK", comp.rate * self.h)
            step.append(f"s = {dostep}({inst}, t, {hk}, 1)")
            step.append(f"if s > {_OK_STATUS}: _fail({k}, 'fmi2DoStep', t, s, n)")
            for t_ in _TSPEC:
                if (name, t_) in out_block:
                    vr, first, cnt = out_block[(name, t_)]
                    keep.append(vr)
                    getter = const("R", wrap(_raw(fmu, _TSPEC[t_][1], _GETSET), _TSPEC[t_][1]))
                    post.append(f"s = {getter}({inst}, {_addr(vr)}, {cnt}, "
                                f"{_addr(G[t_]) + first * G[t_].itemsize})")
                    post.append(f"if s > {_OK_STATUS}: _fail({k}, '{_TSPEC[t_][1]}', t + {hk}, s, n)")
            blocks[name] = (comp.rate, pre + step, post)

        def emit(body, rate):
            if rate == 1:
                lines.extend("        " + b for b in body)
            elif body:
                lines.append(f"        if n % {rate} == 0:")
                lines.extend("            " + b for b in body)

        if gs:
            for name in self._names:
                rate, a, b = blocks[name]
                emit(a + b, rate)
        else:  # Jacobi: everyone steps on the values of the start of the step
            for name in self._names:
                rate, a, _ = blocks[name]
                emit(a, rate)
            for name in self._names:
                rate, _, b = blocks[name]
                emit(b, rate)

        # recording: batched gets straight into the row of the record table
        rec_lines = []
        for t_, (arr, cols) in self._rec.items():
            base = const("RB", _addr(arr))
            stride = arr.strides[0]
            for k, name in enumerate(self._names):
                js = [j for j, (c, _) in enumerate(cols) if c == name]
                if not js:
                    continue
                # columns of one component are contiguous only if listed so: gather
                # per contiguous run so each run is one batched get
                runs, start = [], js[0]
                for a, b in zip(js, js[1:] + [None]):
                    if b != a + 1:
                        runs.append((start, a + 1))
                        start = b
                fmu = self._fmus[name]
                getter = const("RG", wrap(_raw(fmu, _TSPEC[t_][1], _GETSET), _TSPEC[t_][1]))
                for j0, j1 in runs:
                    vr = np.array([cols[j][1].valueReference for j in range(j0, j1)], np.uint32)
                    keep.append(vr)
                    rec_lines.append(f"s = {getter}({const('C', fmu.component)}, {_addr(vr)}, "
                                     f"{j1 - j0}, ra{t_} + {j0 * arr.itemsize})")
                    rec_lines.append(f"if s > {_OK_STATUS}: _fail({k}, '{_TSPEC[t_][1]}', "
                                     f"t + H, s, n)")
            rec_lines.insert(0, f"ra{t_} = {base} + ((n + 1) // E) * {stride}")
        if rec_lines:
            lines.append("        if n % E == E - 1:")
            lines.extend("            " + r for r in rec_lines)
        ns["_keep"] = keep
        self.loop_source = "\n".join(lines)
        exec(compile(self.loop_source, f"<cosim loop {sys_.scenario.name}>", "exec"), ns)

        # publish the initial outputs into G before the first step
        for name in self._names:
            for t_ in _TSPEC:
                if (name, t_) in out_block:
                    vr, first, cnt = out_block[(name, t_)]
                    f = _raw(self._fmus[name], _TSPEC[t_][1], _GETSET)
                    s = f(self._fmus[name].component, _addr(vr), cnt,
                          _addr(G[t_]) + first * G[t_].itemsize)
                    if s > _OK_STATUS:
                        self._fail_hook(self._names.index(name), _TSPEC[t_][1],
                                        sys_.experiment.start, s, 0)
        for t_ in _TSPEC:  # delayed slots start as the start-time outputs
            if dsrc[t_]:
                G[t_][nlive[t_]:] = G[t_][dsrc[t_]]
        return ns["loop"]

    @staticmethod
    def _fail_hook(comp, call, t, status, n):
        raise _StepFailure(comp, call, t, status, n)
