"""The adaptive mode (``model.kind = "adaptive"``): a shared-node mesh whose faces are inserted as
cohesive cracks when they reach their strength, and whose vertices split where the cracks meet.

* :mod:`gdem_fracture.adaptive.system` -- the system the integrator advances (insertion, forces,
  checkpoints, output at the tet corners);
* :mod:`gdem_fracture.adaptive.topology` -- the interior faces and the vertex split (Pandolfi &
  Ortiz 2002).

The kernels are in :mod:`gdem_fracture.kernels.cohesive_faces`; the extrinsic laws in
``constitutive/`` (``camacho_ortiz``, ``exponential_extrinsic``). docs/adaptive-fracture.md.
"""
