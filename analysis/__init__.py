"""python-control analysis of the SOTM loops, one topic per module.

* :mod:`analysis.linearize`: CasADi Jacobians of ``SotmGimbal`` at an operating point
  into a named ``control.StateSpace`` (sliding / sticking views of Coulomb friction);
* :mod:`analysis.loops`: the PD part ``Kv (edot + lambda e)`` around it, the 3x3 loop,
  per-axis loop-at-a-time L, S, T, margins, Ms, bandwidth, disk margins;
* :mod:`analysis.rejection`: vehicle rotation -> pointing error through the loop;
* :mod:`analysis.frf`: stepped-sine frequency response measured on the FMUs in
  co-simulation, against the linear one;
* :mod:`analysis.workspace`: margins and bandwidth over elevation and azimuth;
* :mod:`analysis.report`: ``cosim report``, the self-contained HTML report and
  ``analysis.json``;
* :mod:`analysis.metrics`, :mod:`analysis.paper_figures`: the paper scenario's
  pointing metrics and Figs. 3-6.

Submodules are imported on use (``from analysis.loops import analyze_loops``), so
that importing the package stays cheap for the CLI.
"""
