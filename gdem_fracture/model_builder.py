"""From a validated scenario to a ready system: mesh, checks, ordering, particles or continuum."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import constitutive
from gdem_fracture.mesh.checks import check_mesh
from gdem_fracture.mesh.ordering import sort_tets
from gdem_fracture.mesh.quality import mesh_quality
from gdem_fracture.mesh.tet_mesh import TetMesh
from gdem_fracture.scene import RandomField, Scenario
from gdem_fracture.systems import ContinuumSystem, Failure, ParticleSystem


def build_mesh(scenario: Scenario) -> TetMesh:
    """The scenario's mesh, checked and ordered. A generated one (the rod, MESH_BUILDERS) comes
    from the mesh cache when the same generator ran with the same parameters before
    (gdem_fracture.mesh.cache: bitwise the same mesh, no gmsh); a mesh file is read."""
    spec = scenario.mesh
    if spec.generator == "file":
        from gdem_fracture.mesh.reader import read_mesh

        mesh = read_mesh(spec.file, scale=spec.scale, fix_orientation=spec.fix_orientation)
    else:
        import importlib

        from gdem_fracture.mesh import MESH_BUILDERS
        from gdem_fracture.mesh.cache import cached_mesh

        if spec.generator == "rod":
            module, fn = "gdem_fracture.mesh.rod", "build_rod"
            kwargs = dict(length=spec.length, diameter=spec.diameter, n_tets=spec.n_tets,
                          element_size=spec.element_size, optimize=spec.optimize, exact_volume=False)
        else:
            module, fn = MESH_BUILDERS[spec.generator]
            kwargs = dict(spec.builder_args)
        mesh = cached_mesh(spec.generator, f"{module}.{fn}", kwargs,
                           lambda: getattr(importlib.import_module(module), fn)(**kwargs))
    check_mesh(mesh)
    mesh, _ = sort_tets(mesh, spec.sort_axis)
    return mesh


@dataclass
class Model:
    mesh: TetMesh
    quality: dict
    system: object


def bond_law(scenario: Scenario):
    b = scenario.bond
    if not isinstance(b.law, str):  # a law object given from Python (gdem_fracture.api)
        return b.law
    return constitutive.load_user_law(str(b.law_file)) if b.law_file else constitutive.get_law(b.law)


def draw_field(field: RandomField, parameter, n: int) -> np.ndarray:
    """(n,) per-bond values of a random parameter, reproducible from its seed."""
    rng = np.random.default_rng(field.seed)
    if field.distribution == "normal":
        values = rng.normal(field.a, field.b, n)
    elif field.distribution == "uniform":
        values = rng.uniform(field.a, field.b, n)
    else:
        values = field.a * rng.weibull(field.b, n)
    lo = parameter.minimum if np.isfinite(parameter.minimum) else -np.inf
    floor = np.nextafter(lo, np.inf) if not parameter.minimum_inclusive else lo
    return np.clip(values, floor, parameter.maximum)


def region_parameters(regions, mesh: TetMesh, params: dict) -> dict:
    """``params`` with each [[bond.regions]] entry's parameters on its bonds (per-bond (n_bonds,)
    arrays in the face_adjacency order, like random fields); later regions override earlier ones."""
    from gdem_fracture.errors import InputError
    from gdem_fracture.mesh.checks import FACE_NODES, face_adjacency
    from gdem_fracture.selectors import describe, face_mask

    pairs, faces = face_adjacency(mesh.tets)
    triplets = mesh.tets[pairs[:, 0][:, None], FACE_NODES[faces[:, 0]]]
    params = dict(params)
    for i, region in enumerate(regions):
        on = face_mask(mesh, triplets, region.faces)
        if region.outside:
            on = ~on
        if not on.any():
            label = f" '{region.name}'" if region.name else ""
            where = "every interior face is inside" if region.outside else "selects no interior face"
            raise InputError(f"[bond] regions.{i}{label} ({'outside ' if region.outside else ''}"
                             f"{describe(region.faces)}): {where}",
                             "select interior faces (a face is taken when all 3 of its nodes are selected)")
        for name, value in region.parameters.items():
            base = np.broadcast_to(np.asarray(params[name], dtype=np.float64), on.shape)
            params[name] = np.where(on, float(value), base)
    return params


def build_system(scenario: Scenario, mesh: TetMesh, kind: str | None = None):
    kind = kind or scenario.model.kind
    corot = scenario.model.kinematics == "corotational"
    bodies = getattr(scenario, "bodies", ())
    if kind == "continuum":
        return ContinuumSystem(mesh, scenario.material, corotational=corot, bodies=bodies)
    law = bond_law(scenario)
    if kind == "adaptive":
        if bodies:
            from gdem_fracture.errors import InputError

            raise InputError('[[bodies]] (tets with their own material) do not work with [model] kind = "adaptive" yet',
                             'use kind = "particles" or "continuum", or one material')
        return _adaptive_system(scenario, mesh, law, corot)
    params = _bond_parameters(scenario, mesh, law)
    failure = None
    spec = scenario.failure
    if spec.criterion is not None:
        from constitutive.failure import get_criterion

        failure = Failure(criterion=get_criterion(spec.criterion), parameters=spec.parameters,
                          contact=spec.contact, contact_stiffness=spec.contact_stiffness)
    unbonded = _interior_faces(mesh, scenario.bond.unbonded, "unbonded", "the faces of the pre-crack")
    return ParticleSystem(mesh, scenario.material, law, params, corotational=corot, failure=failure,
                          unbonded=unbonded, bodies=bodies)


def _bond_parameters(scenario: Scenario, mesh: TetMesh, law) -> dict:
    """The law's parameters: scalars, and per interior face (face_adjacency order) the random fields
    and the [[bond.regions]] values."""
    params = dict(law.parameter_values(scenario.bond.parameters))
    if scenario.bond.fields:
        from gdem_fracture.mesh.checks import face_adjacency

        n_bonds = face_adjacency(mesh.tets)[0].shape[0]
        declared = {p.name: p for p in law.parameters}
        for name, field in scenario.bond.fields.items():
            params[name] = draw_field(field, declared[name], n_bonds)
    if scenario.bond.regions:
        params = region_parameters(scenario.bond.regions, mesh, params)
    return params


def _interior_faces(mesh: TetMesh, selector, key: str, what: str):
    """(n_faces,) bool of the interior faces ``selector`` takes (all 3 nodes selected), or None."""
    if selector is None:
        return None
    from gdem_fracture.mesh.checks import FACE_NODES, face_adjacency
    from gdem_fracture.selectors import face_mask

    pairs, faces = face_adjacency(mesh.tets)
    triplets = mesh.tets[pairs[:, 0][:, None], FACE_NODES[faces[:, 0]]]
    mask = face_mask(mesh, triplets, selector)
    if not mask.any():
        from gdem_fracture.errors import InputError
        from gdem_fracture.selectors import describe

        raise InputError(f"[bond] {key} ({describe(selector)}) selects no interior face",
                         f"select {what} (a face is taken when all 3 of its nodes are selected)")
    return mask


def _adaptive_system(scenario: Scenario, mesh: TetMesh, law, corotational: bool):
    """Shared nodes; every interior face (or those [bond] insertion selects) may crack; [bond]
    unbonded faces are cracked from the start; an intrinsic law is on the [bond] bonded faces."""
    from gdem_fracture.adaptive.system import AdaptiveSystem

    b = scenario.bond
    return AdaptiveSystem(mesh, scenario.material, law, _bond_parameters(scenario, mesh, law), corotational=corotational,
                          precracked=_interior_faces(mesh, b.unbonded, "unbonded", "the faces of the pre-crack"),
                          insertable=_interior_faces(mesh, b.insertion, "insertion", "the faces that may crack"),
                          check_interval=scenario.model.insertion_interval,
                          bonded=_interior_faces(mesh, b.bonded, "bonded", "the faces bonded from the start"))


def build_model(scenario: Scenario, mesh: TetMesh | None = None) -> Model:
    """The scenario's system on its own mesh, or on ``mesh`` (a TetMesh given from Python: it is
    checked and ordered here as a generated one is)."""
    if mesh is None:
        mesh = build_mesh(scenario)
    else:
        check_mesh(mesh)
        mesh, _ = sort_tets(mesh, scenario.mesh.sort_axis)
    quality = mesh_quality(mesh)
    system = build_system(scenario, mesh)
    if getattr(scenario, "contact", None) is not None:  # [contact]: general contact (gdem_fracture.contact)
        from gdem_fracture.contact import GeneralContact

        system.general_contact = GeneralContact(system, scenario.contact)
    return Model(mesh=mesh, quality=quality, system=system)
