"""Benchmark of the co-simulation master: its own overhead, and libcosim on the same run.

    .venv/bin/python benchmarks/master.py [--steps N] [--repeat R] [--scenario S]

For the open-loop demo system (BaseMotion -> SotmGimbal -> RfBeacon, 3 FMUs) it
measures, best of R repeats:

* ``loop``: wall time of the master's step loop (Gauss-Seidel and Jacobi);
* ``in FMU calls``: the same loop with every raw FMI call timed
  (``Master(wrap_call=...)``): the sum of the call intervals less the cost of the
  timer itself. This counts ctypes' argument conversion as time in the call;
* ``empty C``: the same loop with every FMI function replaced by an empty C
  function of the same prototype (compiled here with ``cc``; the real FMUs are
  instantiated and initialised first): the master's own time, ctypes' argument
  conversion included. This is the headline overhead per component-step
  (= that loop / (steps x FMUs)); less the measured cost of one empty ctypes call,
  what remains is pure Python;
* libcosim (``libcosimpy``): ``simulate_until`` over the same steps, no observer,
  and the ratio master loop / libcosim.

Recording is off in both (one variable at the last step for the master).
"""

from __future__ import annotations

import argparse
import ctypes
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cosim.master import _DOSTEP, _GETSET, Master  # noqa: E402
from cosim.scenario import find_scenario, load_scenario  # noqa: E402
from cosim.system import bind  # noqa: E402

_PC = time.perf_counter


def timer_cost(n: int = 200_000) -> float:
    """Seconds one ``t = pc(); ... pc() - t`` interval reads with nothing inside."""
    best = float("inf")
    for _ in range(3):
        acc = 0.0
        for _ in range(n):
            t = _PC()
            acc += _PC() - t
        best = min(best, acc / n)
    return best


_NOOP_SRC = ("int gs(void*c,const unsigned*v,unsigned long n,void*x){return 0;}\n"
             "int ds(void*c,double t,double h,int f){return 0;}\n")


def noop_functions(workdir: str):
    """ctypes functions with the master's get/set and doStep prototypes into empty C."""
    c, so = Path(workdir, "noop.c"), Path(workdir, "noop.so")
    c.write_text(_NOOP_SRC)
    subprocess.run([os.environ.get("CC", "cc"), "-O2", "-shared", "-fPIC", str(c),
                    "-o", str(so)], check=True)
    lib = ctypes.CDLL(str(so))
    return (_GETSET(ctypes.cast(lib.gs, ctypes.c_void_p).value),
            _DOSTEP(ctypes.cast(lib.ds, ctypes.c_void_p).value), lib)


def ctypes_cost(gs, ds, n: int = 200_000) -> tuple[float, float]:
    """Seconds per ctypes call of the get/set and doStep prototypes into empty C."""
    buf = (ctypes.c_double * 16)()
    addr = ctypes.addressof(buf)

    def per_call(f, *args):
        best = float("inf")
        for _ in range(3):
            t = _PC()
            for _ in range(n):
                f(*args)
            best = min(best, (_PC() - t) / n)
        return best
    return per_call(gs, 12345, addr, 9, addr), per_call(ds, 12345, 0.5, 1e-3, 1)


class CallTimer:
    """``wrap_call`` for Master: accumulates time inside each raw FMI call."""

    def __init__(self):
        self.seconds, self.calls, self.by_name = 0.0, 0, {}

    def __call__(self, f, name):
        def timed(*args, _f=f, _pc=_PC):
            t = _pc()
            r = _f(*args)
            self.seconds += _pc() - t
            self.calls += 1
            self.by_name[name] = self.by_name.get(name, 0) + 1
            return r
        return timed


def system_for(scenario, steps: int, algorithm: str):
    sc = load_scenario(find_scenario(scenario))
    sc = sc.with_experiment(stop=sc.experiment.start + steps * sc.experiment.step,
                            algorithm=algorithm)
    first = next(iter(sc.components))
    sc.record = [f"{first}.{next(iter(_outputs(sc, first)))}"]
    sc.record_interval = steps * sc.experiment.step  # one row at the end
    return bind(sc)


def _outputs(sc, comp):
    system = bind(sc)
    return [v.name for v in system.components[comp].outputs()]


def run_master(system, wrap=None) -> float:
    r = Master(system, wrap_call=wrap).run()
    if not r.ok:
        raise SystemExit(f"master run failed: {r.error}")
    return r.info["loop_s"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--scenario", default="open_loop_demo")
    ap.add_argument("--algorithms", nargs="+", default=["gauss-seidel", "jacobi"],
                    choices=["gauss-seidel", "jacobi"])
    args = ap.parse_args(argv)

    dt = timer_cost()
    workdir = tempfile.mkdtemp(prefix="cosim-bench-")
    noop_gs, noop_ds, _lib = noop_functions(workdir)
    c_gs, c_ds = ctypes_cost(noop_gs, noop_ds)
    print(f"timer interval cost {dt * 1e9:.0f} ns; ctypes call into empty C: get/set "
          f"{c_gs * 1e9:.0f} ns, doStep {c_ds * 1e9:.0f} ns")

    def noop(f, name):  # the real FMUs initialise; the loop then calls empty C
        return noop_ds if name == "fmi2DoStep" else noop_gs

    rows = {}
    for algorithm in args.algorithms:
        system = system_for(args.scenario, args.steps, algorithm)
        ncomp = len(system.components)
        loops, inside, empty = [], [], []
        for _ in range(args.repeat):
            loops.append(run_master(system))
            timer = CallTimer()
            timed = run_master(system, timer)
            inside.append((timed, timer.seconds - timer.calls * dt))
            empty.append(run_master(system, noop))
        loop = min(loops)
        timed, fmu = min(inside)
        per = args.steps * ncomp
        calls = timer.calls // args.steps
        rows[algorithm] = loop
        print(f"\nmaster {algorithm}: {args.steps} steps x {ncomp} FMUs, {calls} FMI calls "
              f"per step, best of {args.repeat}")
        print(f"  loop                            {loop * 1e3:8.2f} ms "
              f"({loop / per * 1e6:.2f} us per component-step)")
        print(f"  loop on empty C functions       {min(empty) * 1e3:8.2f} ms "
              f"-> overhead {min(empty) / per * 1e6:.2f} us per component-step (incl. ctypes)")
        n_ds = timer.by_name.get("fmi2DoStep", 0) // args.steps
        marshal = args.steps * ((calls - n_ds) * c_gs + n_ds * c_ds)
        print(f"  same, less ctypes call cost     {(min(empty) - marshal) * 1e3:8.2f} ms "
              f"-> overhead {(min(empty) - marshal) / per * 1e6:.2f} us per component-step")
        print(f"  timed loop {timed * 1e3:.2f} ms, inside FMU calls {fmu * 1e3:.2f} ms "
              f"-> overhead {(timed - fmu) / per * 1e6:.2f} us per component-step")

    from cosim.libcosim import available, run_libcosim
    reason = available()
    if reason:
        print(f"\nlibcosim: skipped ({reason})")
        return 0
    system = system_for(args.scenario, args.steps, "jacobi")
    walls = [run_libcosim(system, record=False)[1] for _ in range(args.repeat)]
    lib = min(walls)
    print(f"\nlibcosim (libcosimpy, fixed-step, no observer): {lib * 1e3:.2f} ms "
          f"({lib / (args.steps * len(system.components)) * 1e6:.2f} us per component-step)")
    for algorithm, loop in rows.items():
        print(f"  ratio master {algorithm} / libcosim = {loop / lib:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
