"""FMI 2.0 Co-Simulation FMUs from :class:`models.block.Block` models.

Modules, one topic each:

* :mod:`fmus.layout`: value references (time, parameters, inputs, outputs, states);
* :mod:`fmus.codegen`: CasADi-generated C (``<Name>_init/_step/_output``) and the
  per-FMU ``model.h`` description the wrapper reads;
* ``fmus/c/fmi2_wrapper.c``: the one hand-written FMI 2.0 CS wrapper shared by all FMUs;
* :mod:`fmus.model_description`, :mod:`fmus.units`: ``modelDescription.xml``;
* :mod:`fmus.documentation`: ``documentation/index.html``;
* :mod:`fmus.build`: compile and zip; ``build_fmu``, ``build_all``, ``ensure_built``,
  ``BuildError``;
* :mod:`fmus.slave`: raw FMI calls through fmpy with a message-collecting logger
  (tests, benchmarks).

Importing this package imports nothing heavy; use the submodules.
"""
