"""The paper's experiments (figures 4-8): thin, declarative definitions on the public API.

Installed as the top-level package ``quadlaw_experiments``; the library never imports it.

* :mod:`.definitions` - what to fly (``Experiment``, ``Sweep``, ``FIGURES``), as data;
* :mod:`.runner` - batched simulation, saved series, the metrics rows;
* :mod:`.figures` - ``figure_lines`` and the figures, drawn from the saved series;
* :mod:`.claims` - the claims C1-C6 as rules on the metrics table;
* :mod:`.report` - REPORT.md;
* :mod:`.paper` - ``run(out_dir, quick=False)``, also ``python -m quadlaw_experiments.paper OUT``.
"""
