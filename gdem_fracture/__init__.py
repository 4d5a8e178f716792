"""gdem-fracture: Galerkin-DEM particle assemblies (bonded deformable tets) with fracture.

The public interface is :mod:`gdem_fracture.api`, re-exported here (``gdem_fracture.Simulation``,
``gdem_fracture.Results``, ...; the list is in docs/api.md). Names are imported on first use, so
``import gdem_fracture`` stays cheap.
"""

__version__ = "0.1.0"

_API = ("Simulation", "Results", "Fields", "Bond", "Material", "Model", "Time", "Output", "Reference", "Traction",
        "Velocity", "Failure", "Gauge", "RandomField", "Box", "Plane", "Group", "Constant", "SmoothRamp", "HalfSine",
        "ThesisPulse", "Table", "rod", "notched_beam", "dcb", "SeriesRecorder", "BondRegion", "InitialVelocity",
        "InitialVelocityField", "InitialRigidMotion", "Contact", "Body")


def __getattr__(name):
    if name in _API:
        from gdem_fracture import api

        return getattr(api, name)
    raise AttributeError(f"module 'gdem_fracture' has no attribute '{name}'")


def __dir__():
    return sorted(list(globals()) + list(_API))


__all__ = list(_API)
