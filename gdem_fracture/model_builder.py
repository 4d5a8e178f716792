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
    spec = scenario.mesh
    if spec.generator == "rod":
        from gdem_fracture.mesh.rod import build_rod

        mesh = build_rod(length=spec.length, diameter=spec.diameter, n_tets=spec.n_tets,
                         element_size=spec.element_size, optimize=spec.optimize, exact_volume=False)
    elif spec.generator == "file":
        from gdem_fracture.mesh.reader import read_mesh

        mesh = read_mesh(spec.file, scale=spec.scale, fix_orientation=spec.fix_orientation)
    else:
        import importlib

        from gdem_fracture.mesh import MESH_BUILDERS

        module, fn = MESH_BUILDERS[spec.generator]
        mesh = getattr(importlib.import_module(module), fn)(**spec.builder_args)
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


def build_system(scenario: Scenario, mesh: TetMesh, kind: str | None = None):
    kind = kind or scenario.model.kind
    corot = scenario.model.kinematics == "corotational"
    if kind == "continuum":
        return ContinuumSystem(mesh, scenario.material, corotational=corot)
    law = bond_law(scenario)
    params = dict(law.parameter_values(scenario.bond.parameters))
    failure = None
    spec = scenario.failure
    if spec.criterion is not None:
        from constitutive.failure import get_criterion

        failure = Failure(criterion=get_criterion(spec.criterion), parameters=spec.parameters,
                          contact=spec.contact, contact_stiffness=spec.contact_stiffness)
    if scenario.bond.fields:
        from gdem_fracture.mesh.checks import face_adjacency

        n_bonds = face_adjacency(mesh.tets)[0].shape[0]
        declared = {p.name: p for p in law.parameters}
        for name, field in scenario.bond.fields.items():
            params[name] = draw_field(field, declared[name], n_bonds)
    unbonded = None
    if scenario.bond.unbonded is not None:
        from gdem_fracture.mesh.checks import FACE_NODES, face_adjacency
        from gdem_fracture.selectors import face_mask

        pairs, faces = face_adjacency(mesh.tets)
        triplets = mesh.tets[pairs[:, 0][:, None], FACE_NODES[faces[:, 0]]]
        unbonded = face_mask(mesh, triplets, scenario.bond.unbonded)
        if not unbonded.any():
            from gdem_fracture.errors import InputError
            from gdem_fracture.selectors import describe

            raise InputError(f"[bond] unbonded ({describe(scenario.bond.unbonded)}) selects no interior face",
                             "select the faces of the pre-crack (a face is taken when all 3 of its nodes are selected)")
    return ParticleSystem(mesh, scenario.material, law, params, corotational=corot, failure=failure,
                          unbonded=unbonded)


def build_model(scenario: Scenario) -> Model:
    mesh = build_mesh(scenario)
    quality = mesh_quality(mesh)
    return Model(mesh=mesh, quality=quality, system=build_system(scenario, mesh))
