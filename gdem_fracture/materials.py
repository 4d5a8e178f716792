"""The bodies of a scene and the material of every tet (``[[bodies]]``).

A scene has one ``[material]``; ``[[bodies]]`` give some of its tets another one (a steel ball on a
glass plate, a bimaterial bar). Each body is a name, a tet selector (a volume physical group, or
any node selector: a tet belongs to the body when its four nodes are picked) and its own density,
Young's modulus and Poisson's ratio. A tet in no body has the ``[material]``; a tet in two bodies
is an input error. Bodies that touch share their nodes (continuum) or are bonded like any two tets
(particles: the bond law and its ``[[bond.regions]]`` decide the interface); bodies that do not
touch meet through general contact (``[contact]``).

How the engine uses it. The lumped masses take each tet's density. The tet kernels take one
(lambda, mu) pair; their forces, energies and stiffness are linear in it for given kinematics (the
co-rotated frame depends on the displacements only), so a scene with several materials evaluates
the tets twice with the same kernels: once with (1, 0) and each tet's volume times its lambda,
once with (0, 1) and the volume times its mu, and sums (:meth:`TetMaterials.passes`). A scene
whose tets all have one material takes the single evaluation it always did (bitwise the same run
as without ``[[bodies]]``). A rank of a distributed run takes its tets' part of the field
(:meth:`TetMaterials.take`). Not yet with several materials: the fused step (the staged step is
taken), stiffness-proportional damping, the adaptive mode (each refused or replaced with one line).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from gdem_fracture.errors import InputError
from gdem_fracture.kernels.tet_element import NO_STRESS, element_forces, lame
from gdem_fracture.scene import BodySpec, GroupSelector, MaterialSpec


def tet_mask(mesh, selector) -> np.ndarray:
    """(n_tets,) bool: the tets a selector picks (a volume group: its tets; otherwise the tets whose
    four nodes it picks)."""
    from gdem_fracture.selectors import _group, point_mask

    if isinstance(selector, GroupSelector):
        group = _group(mesh, selector)
        if group.dim == 3:
            mask = np.zeros(mesh.n_tets, dtype=bool)
            mask[np.asarray(group.entities, dtype=np.int64)] = True
            return mask
    return point_mask(mesh, selector)[mesh.tets].all(axis=1)


@dataclass(frozen=True)
class TetMaterials:
    """The material of every tet: ``body`` (T,) index into ``names`` (0: the ``[material]``),
    ``density``, ``lam``, ``mu`` (T,) SI, and whether one material holds everywhere."""

    names: tuple
    materials: tuple  # MaterialSpec per name
    body: np.ndarray
    density: np.ndarray
    lam: np.ndarray
    mu: np.ndarray
    uniform: bool

    def take(self, tets: np.ndarray) -> "TetMaterials":
        """The material field of the tets ``tets`` (a sub-mesh's, in its order: a rank's piece of a
        distributed run). ``uniform`` stays the whole scene's, so the piece evaluates its tets the
        way the whole scene does (one pass, or the lambda and mu passes), bit for bit."""
        tets = np.asarray(tets, dtype=np.int64)
        return replace(self, body=self.body[tets], density=self.density[tets], lam=self.lam[tets], mu=self.mu[tets])

    def passes(self, volume: np.ndarray) -> list[tuple[np.ndarray, float, float]]:
        """[(volume, lambda, mu)] whose tet evaluations sum to this material field's (one pass with
        the scalars when uniform, else the lambda and the mu passes with weighted volumes)."""
        if self.uniform:
            return [(volume, float(self.lam[0]), float(self.mu[0]))]
        return [(np.ascontiguousarray(volume * self.lam), 1.0, 0.0), (np.ascontiguousarray(volume * self.mu), 0.0, 1.0)]

    def summary(self) -> list[dict]:
        counts = np.bincount(self.body, minlength=len(self.names))
        return [{"name": n, "tets": int(c), "density_kg_m3": m.density, "young_modulus_Pa": m.young_modulus,
                 "poisson_ratio": m.poisson_ratio} for n, m, c in zip(self.names, self.materials, counts)]


def tet_materials(mesh, material: MaterialSpec, bodies=()) -> TetMaterials:
    """The material field of ``mesh``: ``material`` everywhere but in the tets of ``bodies``."""
    T = mesh.n_tets
    body = np.zeros(T, dtype=np.int64)
    names, mats = ["material"], [material]
    for k, b in enumerate(bodies, start=1):
        mask = tet_mask(mesh, b.tets)
        if not mask.any():
            from gdem_fracture.selectors import describe

            raise InputError(f"body '{b.name}' ({describe(b.tets)}) holds no tet",
                             "select the body's tets by a volume physical group, or a box or group holding all "
                             "four nodes of its tets")
        twice = mask & (body > 0)
        if twice.any():
            other = names[int(body[np.argmax(twice)])]
            raise InputError(f"body '{b.name}' and body '{other}' share {int(twice.sum())} tets",
                             "give every tet at most one body (narrow one of the selectors)")
        body[mask] = k
        names.append(b.name)
        mats.append(b.material)
    lame_of = [lame(m.young_modulus, m.poisson_ratio) for m in mats]
    density = np.array([m.density for m in mats])[body]
    lam = np.array([lm[0] for lm in lame_of])[body]
    mu = np.array([lm[1] for lm in lame_of])[body]
    uniform = bool(np.all(density == density[0]) and np.all(lam == lam[0]) and np.all(mu == mu[0]))
    return TetMaterials(tuple(names), tuple(mats), body, density, lam, mu, uniform)


def uniform_materials(mesh, material: MaterialSpec) -> TetMaterials:
    return tet_materials(mesh, material, ())


def tet_forces(system, u, f, corotational, energy, stress=NO_STRESS):
    """``element_forces`` of the system's tets with their materials (overwrites f; ``energy`` (T,)
    and ``stress`` (6, T) as there). Several materials: two evaluations summed."""
    g = system.geometry
    tm = system.tet_material
    if tm.uniform:
        element_forces(u, f, g.grad, g.volume, system.lam, system.mu, corotational, energy, stress)
        return
    # the weighted volumes and the second pass's arrays, made once per system (not per step)
    cache = getattr(system, "_tet_passes", None)
    if cache is None or cache[0] is not g.volume:
        cache = system._tet_passes = (g.volume, tm.passes(g.volume))
    (v1, l1, m1), (v2, l2, m2) = cache[1]
    scratch = getattr(system, "_tet_scratch", None)
    if scratch is None or [a.shape for a in scratch] != [f.shape, energy.shape, stress.shape]:
        scratch = system._tet_scratch = (np.empty_like(f), np.empty_like(energy), np.empty_like(stress))
    f2, e2, s2 = scratch  # element_forces overwrites them (energy and stress where wanted)
    want_e = energy.shape[0] == g.volume.shape[0]
    want_s = stress.shape[1] == g.volume.shape[0]
    element_forces(u, f, g.grad, v1, l1, m1, corotational, energy, stress)
    element_forces(u, f2, g.grad, v2, l2, m2, corotational, e2, s2)
    f += f2
    if want_e:
        energy += e2
    if want_s:  # the passes' stresses are those of lambda = 1 and of mu = 1
        stress *= tm.lam[None, :]
        stress += s2 * tm.mu[None, :]


def scaled_geometries(system):
    """[(geometry, lambda, mu)] whose sum is the tets' stiffness (for row sums and element matrices)."""
    g = system.geometry
    return [(replace(g, volume=v), lam, mu) for v, lam, mu in system.tet_material.passes(g.volume)]


__all__ = ["TetMaterials", "tet_materials", "uniform_materials", "tet_mask", "tet_forces", "scaled_geometries",
           "BodySpec"]
