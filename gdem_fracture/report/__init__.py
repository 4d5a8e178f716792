"""Reports on finished runs.

* :mod:`.fracture` -- the notched-beam (Petersson) and DCB fracture report: errors against the
  references, energy checks, the ``fracture`` block of ``summary.json`` (written by ``gdem run``
  itself through :func:`gdem_fracture.report.fracture.fracture_summary`);
* :mod:`.fracture_plots` -- its figures (load-deflection, load-CMOD, crack length, energies,
  the 3-D damage render);
* :mod:`.crack_plots` -- the figures of the crack analytics (:mod:`gdem_fracture.analysis.cracks`):
  the crack map, tip speed against time.

Nothing heavy is imported here: matplotlib and pyvista load only when a figure is drawn.
"""
