"""Small systems shared by the engine tests."""
import numpy as np

import constitutive
from gdem_fracture.mesh.box import structured_box
from gdem_fracture.scene import MaterialSpec
from gdem_fracture.systems import ContinuumSystem, ParticleSystem

ALU = MaterialSpec(density=2789.0, young_modulus=72.8e9, poisson_ratio=0.33)


def box_mesh(n=(3, 2, 2), h=0.01):
    return structured_box(n, tuple(h * k for k in n))


def particles(mesh, alpha=100.0, h=0.01, corotational=True, material=ALU):
    """Particle system with bond stiffness K = alpha * E / h."""
    law = constitutive.get_law("linear_elastic")
    return ParticleSystem(mesh, material, law, {"stiffness": alpha * material.young_modulus / h},
                          corotational=corotational)


def continuum(mesh, corotational=True, material=ALU):
    return ContinuumSystem(mesh, material, corotational=corotational)


def rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
