"""The public Python interface: build a scene, run it, read its results back.

    import gdem_fracture as gf

    sim = gf.Simulation.from_toml("scenarios/thesis_rod_longitudinal.toml", {"time.end": 2e-4})
    res = sim.run(out="results/rod")            # a Results
    res.summary["errors"], res.series["kinetic"], res.sections["velocity"]

or the same scene from Python objects alone (no file anywhere):

    sim = gf.Simulation(
        mesh=gf.rod(length=1.0, diameter=0.02, n_tets=1931),      # or a meshio.Mesh, or (points, tets)
        material=gf.Material(density=2789.0, young_modulus=72.8e9, poisson_ratio=0.33),
        bond=gf.Bond("linear_elastic", {"stiffness": 100 * 72.8e9 / 1e-3}),
        loads=[gf.Traction(gf.Box((-0.01, -0.01, 0.5), (0.01, 0.01, 0.51)), (0, 0, -1), gf.ThesisPulse())],
        time=gf.Time(end=2e-4),
        output=gf.Output(sections=(0.25, 0.0)),
        reference=gf.Reference("semi_infinite_rod", loaded_end=0.5),
    )

``gdem run`` is a front-end over exactly this class. Everything is SI (m, kg, s, Pa, N; a bond
stiffness is N/m^3). A run writes its folder (results.h5, summary.json, fields/, plots) where
``out`` says, or in a fresh temporary folder (``Results.path``) when no ``out`` is given.
"""
from __future__ import annotations

import dataclasses
import json
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gdem_fracture.errors import InputError
from gdem_fracture.mesh.tet_mesh import TetMesh
from gdem_fracture import scene as _scene

# the engine's value types (gdem_fracture.scene), under their public names
BondSpec, FailureSpec, MaterialSpec, MeshSpec, ModelSpec = (_scene.BondSpec, _scene.FailureSpec, _scene.MaterialSpec,
                                                            _scene.MeshSpec, _scene.ModelSpec)
OutputSpec, ReferenceSpec, Scenario, TimeSpec = _scene.OutputSpec, _scene.ReferenceSpec, _scene.Scenario, _scene.TimeSpec
TractionLoad, VelocityLoad, RandomField, Gauge = _scene.TractionLoad, _scene.VelocityLoad, _scene.RandomField, _scene.Gauge
BondRegion = _scene.BondRegion
InitialVelocity, InitialVelocityField, InitialRigidMotion = (_scene.InitialVelocity, _scene.InitialVelocityField,
                                                             _scene.InitialRigidMotion)
Constant, SmoothRamp, HalfSine, ThesisPulse, Table = (_scene.Constant, _scene.SmoothRamp, _scene.HalfSine,
                                                      _scene.ThesisPulse, _scene.Table)
Box, Plane, Group = _scene.BoxSelector, _scene.PlaneSelector, _scene.GroupSelector
Material, Model, Time, Output, Reference = MaterialSpec, ModelSpec, TimeSpec, OutputSpec, ReferenceSpec
Traction, Velocity, Failure = TractionLoad, VelocityLoad, FailureSpec
Contact = _scene.ContactSpec
Body = _scene.BodySpec  # Body(name, tets=<selector>, material=Material(...)): [[bodies]] (gdem_fracture.materials)


# ----------------------------------------------------------------------------- meshes
def rod(length: float = 1.0, diameter: float = 0.02, n_tets: int | None = None, element_size: float | None = None,
        optimize: bool = True) -> MeshSpec:
    """The built-in cylindrical rod along z, centred at the origin (m); ``n_tets`` is a target count."""
    return MeshSpec(generator="rod", length=length, diameter=diameter, n_tets=n_tets, element_size=element_size,
                    optimize=optimize)


def notched_beam(**builder_args) -> MeshSpec:
    """The built-in notched beam (keywords of gdem_fracture.mesh.beams.build_notched_beam)."""
    return MeshSpec(generator="notched_beam", builder_args=dict(builder_args))


def dcb(**builder_args) -> MeshSpec:
    """The built-in double cantilever beam (keywords of gdem_fracture.mesh.beams.build_dcb)."""
    return MeshSpec(generator="dcb", builder_args=dict(builder_args))


def as_tet_mesh(mesh) -> TetMesh | None:
    """A TetMesh from a TetMesh, a ``meshio.Mesh`` or a pair ``(points (n, 3), tets (m, 4))`` in m;
    None for a MeshSpec (a generator the run builds, and caches)."""
    if mesh is None or isinstance(mesh, MeshSpec):
        return None
    if isinstance(mesh, TetMesh):
        return mesh
    if hasattr(mesh, "cells") and hasattr(mesh, "points"):  # a meshio.Mesh
        from gdem_fracture.mesh.reader import mesh_from_meshio

        return mesh_from_meshio(mesh)
    if isinstance(mesh, (tuple, list)) and len(mesh) == 2:
        from gdem_fracture.mesh.ordering import compact_points

        points = np.ascontiguousarray(mesh[0], dtype=np.float64)
        tets = np.ascontiguousarray(mesh[1], dtype=np.int64)
        if points.ndim != 2 or points.shape[1] != 3 or tets.ndim != 2 or tets.shape[1] != 4:
            raise InputError(f"a mesh (points, tets) needs shapes (n, 3) and (m, 4), got {points.shape} and "
                             f"{tets.shape}", "pass points as an (n, 3) array in m and tets as (m, 4) node indices")
        return compact_points(TetMesh(points, tets, {}, "<arrays>"))
    raise InputError(f"a mesh must be a meshio.Mesh, (points, tets), a TetMesh or a generator "
                     f"(gdem_fracture.rod(...)), got {type(mesh).__name__}", "pass one of those")


# ----------------------------------------------------------------------------- bonds
@dataclass(frozen=True)
class Bond:
    """A face bond: a law (a built-in name or a ``constitutive.TractionSeparationLaw`` object) and its
    parameters in SI (a stiffness in N/m^3, or ``{"multiple_of_E": 100, "per_length": 1e-3}``).

    ``failure``: None takes the law's default (damage laws fail where their damage reaches 1,
    others never); ``Failure(criterion=None)`` switches failure off; ``Failure("critical_opening",
    {...})`` picks a criterion. ``unbonded``: interior faces left without a bond (a pre-crack);
    ``fields``: parameter name -> RandomField (per-bond values). ``regions``: BondRegion s whose
    faces get their own parameters of the same law (later regions override earlier ones), e.g.
    ``BondRegion(Group("ligament"), {"strength_normal": 4 * f_t}, outside=True)`` (a crack path).
    """

    law: object = "linear_elastic"
    parameters: dict = field(default_factory=dict)
    failure: FailureSpec | None = None
    unbonded: object = None
    fields: dict = field(default_factory=dict)
    regions: tuple = ()
    insertion: object = None  # Model(kind="adaptive"): the interior faces that may crack (default: all)
    bonded: object = None  # Model(kind="adaptive") with an intrinsic law: the faces it bonds from the start

    def law_object(self):
        import constitutive

        if isinstance(self.law, str):
            if self.law.startswith("file:"):
                return _law_error(lambda: constitutive.load_user_law(self.law[5:]))
            return _law_error(lambda: constitutive.get_law(self.law))
        if not isinstance(self.law, constitutive.TractionSeparationLaw):
            raise InputError(f"a bond law must be a law name or a TractionSeparationLaw, got {type(self.law).__name__}",
                             "pass e.g. Bond('linear_elastic', {...}) or Bond(MY_LAW, {...})")
        return self.law

    @staticmethod
    def _si(key, value, units, material):
        """A parameter value in SI: ``{"multiple_of_E": n, "per_length": h}`` is n E / h (N/m^3)."""
        if isinstance(value, dict) and units.get(key) == "N/m^3" and set(value) == {"multiple_of_E", "per_length"}:
            return value["multiple_of_E"] * material.young_modulus / value["per_length"]
        return value

    def specs(self, material: MaterialSpec) -> tuple[BondSpec, FailureSpec]:
        """The validated engine specs (BondSpec, FailureSpec) of this bond."""
        from constitutive.failure import default_criterion, get_criterion

        law = self.law_object()
        units = {p.name: p.unit for p in law.parameters}
        given = {}
        for key, value in self.parameters.items():
            given[key] = self._si(key, value, units, material)
        for key, fld in self.fields.items():
            if not isinstance(fld, RandomField):
                raise InputError(f"bond field '{key}' must be a RandomField", "pass fields={'strength': RandomField(...)}")
            given.setdefault(key, fld.a if fld.distribution != "uniform" else 0.5 * (fld.a + fld.b))
        values = _law_error(lambda: law.parameter_values(given), "bond")
        regions = []
        for i, r in enumerate(self.regions):
            if not isinstance(r, BondRegion):
                raise InputError(f"bond region {i} must be a BondRegion, got {type(r).__name__}",
                                 "pass regions=(BondRegion(faces, {parameter: value}), ...)")
            own = {k: self._si(k, v, units, material) for k, v in r.parameters.items()}
            merged = _law_error(lambda: law.parameter_values({**given, **own}), f"bond regions.{i}")
            regions.append(dataclasses.replace(r, parameters={k: merged[k] for k in own}))
        law_file = None
        name = law.name
        if isinstance(self.law, str) and self.law.startswith("file:"):
            law_file, name = Path(self.law[5:]).resolve(), self.law
        bond = BondSpec(law=name if isinstance(self.law, str) else law, parameters=values, law_file=law_file,
                        unbonded=self.unbonded, fields=dict(self.fields), regions=tuple(regions),
                        insertion=self.insertion, bonded=self.bonded)
        if self.failure is None:
            crit = default_criterion(law)
            return bond, FailureSpec(criterion=crit.name if crit else None)
        if self.failure.criterion is None:
            return bond, FailureSpec()
        crit = _law_error(lambda: get_criterion(self.failure.criterion), "failure")
        _law_error(lambda: crit.check_law(law), "failure")
        fvalues = _law_error(lambda: crit.parameter_values(dict(self.failure.parameters)), "failure")
        return bond, dataclasses.replace(self.failure, criterion=crit.name, parameters=fvalues)


def _law_error(fn, where: str = ""):
    """Call ``fn``; a law's own error becomes the engine's InputError (one line, exit code 2)."""
    from constitutive.errors import LawError

    try:
        return fn()
    except (InputError, LawError) as e:
        raise InputError(f"[{where}] {e.problem}" if where else e.problem, e.fix) from None


# ----------------------------------------------------------------------------- the simulation
class Simulation:
    """One scene, ready to run. Build it from Python objects (the constructor), from a scenario
    file (:meth:`from_toml`), from an engine Scenario (:meth:`from_scene`), or continue a
    stopped run (:meth:`resume`)."""

    def __init__(self, mesh, material: MaterialSpec, *, time: TimeSpec, bond: Bond | None = None, loads=(),
                 model: ModelSpec | None = None, output: OutputSpec | None = None,
                 reference: ReferenceSpec | None = None, recorders=(), name: str = "simulation",
                 description: str = "", initial=(), contact=None, bodies=()):
        """``initial``: initial velocities (InitialVelocity, InitialVelocityField, InitialRigidMotion),
        applied once at t = 0 and summed (gdem_fracture.initial). ``contact``: a Contact, general
        contact among the free surfaces (gdem_fracture.contact; None: none). ``bodies``: Body(name,
        tets, material) parts with their own material (gdem_fracture.materials; the rest has
        ``material``)."""
        tet_mesh = as_tet_mesh(mesh)
        if not isinstance(material, MaterialSpec):
            raise InputError(f"material must be a gdem_fracture.Material, got {type(material).__name__}",
                             "pass Material(density=..., young_modulus=..., poisson_ratio=...)")
        _check_material(material)
        model = model or ModelSpec()
        if not isinstance(model, ModelSpec):
            raise InputError(f"model must be a gdem_fracture.Model, got {type(model).__name__}",
                             "pass Model(kind=..., damping=..., local_damping=..., ...)")
        from gdem_fracture.damping import validate as _check_damping

        _check_damping(model)  # damping, local_damping, stiffness_damping, kinetic_damping: one line each
        for load in loads:
            if not isinstance(load, (TractionLoad, VelocityLoad)):
                raise InputError(f"a load must be a Traction or a Velocity, got {type(load).__name__}",
                                 "pass loads=[Traction(faces, direction, time_function), Velocity(...)]")
        if not isinstance(time, TimeSpec):
            raise InputError(f"time must be a gdem_fracture.Time, got {type(time).__name__}", "pass Time(end=...)")
        from gdem_fracture.initial import validate as _check_initial

        initial = _check_initial(initial)
        from gdem_fracture.contact import validate as _check_contact

        contact = _check_contact(contact, material)
        bodies = _check_bodies(bodies)
        bond = bond or Bond()
        if model.kind == "continuum":
            bond_spec, failure = BondSpec(), FailureSpec()
        else:
            law = bond.law_object()
            intrinsic_on_faces = model.kind == "adaptive" and not law.extrinsic and bond.bonded is not None
            # an intrinsic law with no damage never fails: in adaptive mode no face becomes a bond
            never_fails = model.kind == "adaptive" and not law.extrinsic and not law.damage_state \
                and bond.bonded is None
            if law.extrinsic != (model.kind == "adaptive") and not intrinsic_on_faces and not never_fails:
                raise InputError(f"bond law '{law.name}' is {'' if law.extrinsic else 'not '}extrinsic: it needs "
                                 f"Model(kind={'adaptive' if law.extrinsic else 'particles'!r}), not {model.kind!r}",
                                 "extrinsic laws (camacho_ortiz, exponential_extrinsic) go with the adaptive mode, "
                                 "the others with the particle mode (or the adaptive one on Bond(bonded=...) faces)")
            if bond.bonded is not None and not intrinsic_on_faces:
                raise InputError("Bond(bonded=...) (pre-designated faces of an intrinsic law) applies to "
                                 "Model(kind=\"adaptive\") with an intrinsic law only",
                                 "remove bonded (particle mode bonds every face; an extrinsic law is inserted)")
            if intrinsic_on_faces and bond.insertion is not None:
                raise InputError(f"Bond(insertion=...): law '{law.name}' is intrinsic, it is not inserted (it is on "
                                 "the bonded faces from the start)", "remove insertion, or use an extrinsic law")
            bond_spec, failure = bond.specs(material)
            if model.kind == "adaptive":
                failure = FailureSpec()  # an inserted face separates by its own law
        mesh_spec = mesh if isinstance(mesh, MeshSpec) else MeshSpec(generator="file")
        scene = Scenario(name=name, description=description, mesh=mesh_spec, material=material, model=model,
                         bond=bond_spec, loads=tuple(loads), time=time, output=output or OutputSpec(progress=False, plots=False),
                         reference=reference or ReferenceSpec(), failure=failure, initial=initial, contact=contact,
                         bodies=bodies)
        self._init(dataclasses.replace(scene, document=describe_scene(scene)), tet_mesh)
        self.recorders = list(recorders)

    def _init(self, scene: Scenario, mesh: TetMesh | None = None, checkpoint: dict | None = None,
              folder: Path | None = None):
        self.scene = scene
        self.mesh = mesh
        self.checkpoint = checkpoint
        self.folder = folder
        self.restart = False  # resume of a run stopped before its first checkpoint: start it again there
        self.recorders = []  # more series recorders (gdem_fracture.recording.SeriesRecorder)

    @classmethod
    def from_scene(cls, scene: Scenario, mesh=None) -> "Simulation":
        """A Simulation of an engine :class:`~gdem_fracture.scene.Scenario` (as the TOML loader makes)."""
        sim = cls.__new__(cls)
        sim._init(scene, as_tet_mesh(mesh))
        return sim

    @classmethod
    def from_toml(cls, path, overrides=None) -> "Simulation":
        """The scene of a scenario file; ``overrides``: {"section.key": value} or ["section.key=value", ...]."""
        from gdem_fracture.scenario import load_scenario

        return cls.from_scene(load_scenario(path, _override_list(overrides)))

    @classmethod
    def resume(cls, folder, overrides=None) -> "Simulation":
        """Continue the run whose results are in ``folder`` from its last checkpoint (bitwise).

        ``overrides`` may only change what cannot alter the past: ``time.end`` (beyond the
        checkpoint), the output and checkpoint intervals, plots, progress; anything else is
        refused with the keys named (gdem_fracture.resume_policy)."""
        from gdem_fracture.checkpoint import read_checkpoint
        from gdem_fracture.resume_policy import apply_resume_overrides
        from gdem_fracture.scenario import parse_scenario

        folder = Path(folder)
        start = folder / "scenario.json"
        if not (folder / "checkpoint.h5").is_file() and start.is_file():
            # stopped before its first checkpoint (while meshing, say): it restarts from t = 0
            saved = json.loads(start.read_text())
            doc, source = saved["document"], Path(saved["source"]) if saved["source"] else folder / "scenario.toml"
            if doc.get("built_from") == "python":
                raise InputError(f"the run in {folder} was built from Python objects, not a scenario file",
                                 "run it again from Python")
            from gdem_fracture.scenario.overrides import apply_overrides

            sim = cls.from_scene(parse_scenario(apply_overrides(doc, _override_list(overrides)), source.parent,
                                                source=source))
            sim.folder, sim.restart = folder, True
            return sim
        ckpt = read_checkpoint(folder)
        doc = ckpt["scenario_document"]
        if doc.get("built_from") == "python":
            raise InputError(f"the run in {folder} was built from Python objects, not a scenario file",
                             "continue it from Python: Simulation(...).run(out=FOLDER, resume=True)")
        doc, _ = apply_resume_overrides(doc, _override_list(overrides), dt=float(ckpt["dt"]),
                                        checkpoint_time=float(ckpt["time"]))
        source = Path(ckpt["scenario_source"]) if ckpt["scenario_source"] else folder / "scenario.toml"
        sim = cls.from_scene(parse_scenario(doc, source.parent, source=source))
        sim.checkpoint, sim.folder = ckpt, folder
        return sim

    def replace(self, **parts) -> "Simulation":
        """A copy with some scene parts replaced, e.g. ``sim.replace(time=Time(end=1e-4))`` or
        ``sim.replace(bond=Bond("linear_elastic", {"stiffness": 7.28e14}))`` (a Bond sets the failure too)."""
        if isinstance(parts.get("bond"), Bond):
            material = parts.get("material", self.scene.material)
            parts["bond"], parts["failure"] = parts["bond"].specs(material)
        if "initial" in parts:
            from gdem_fracture.initial import validate as _check_initial

            parts["initial"] = _check_initial(parts["initial"])
        if "bodies" in parts:
            parts["bodies"] = _check_bodies(parts["bodies"])
        if "contact" in parts:
            from gdem_fracture.contact import validate as _check_contact

            parts["contact"] = _check_contact(parts["contact"], parts.get("material", self.scene.material))
        scene = dataclasses.replace(self.scene, **parts)
        if scene.document.get("built_from") == "python":
            scene = dataclasses.replace(scene, document=describe_scene(scene))
        sim = Simulation.from_scene(scene, self.mesh)
        sim.recorders = list(self.recorders)
        return sim

    def build(self):
        """The built model (mesh, quality, system) without running: for inspection."""
        from gdem_fracture.model_builder import build_model

        return build_model(self.scene, self.mesh)

    def check(self, force: bool = False) -> dict:
        """Validate scene and mesh and choose the step, run nothing (what ``gdem check`` prints):
        n_tets, n_bonds, n_nodes, mode, dt, dt_stable, limited_by, n_steps, mass_scaling, cost.
        Implausible scenes (gdem_fracture.plausibility) raise InputError unless ``force``."""
        import numba

        from gdem_fracture.kernels import threads_for
        from gdem_fracture.loads.nodal import resolve_loads
        from gdem_fracture.plausibility import check_plausible
        from gdem_fracture.run import choose_time_step, resolve_gauges

        scene = self.scene
        check_plausible(scene, force=force)  # a mesh target or a user dt beyond the limits: before meshing
        model = self.build()
        s = model.system
        numba.set_num_threads(threads_for(s.n_tets))  # as a run: a small scene on one thread
        resolve_loads(s, scene.loads)
        from gdem_fracture.initial import resolve_initial

        resolve_initial(s, scene.initial)  # an initial velocity whose selector picks no node: refused here
        mass_info = None
        if scene.time.mass_scaling_dt:
            from gdem_fracture.stable_dt import mass_scaling

            mass_info = mass_scaling(s, scene.time.mass_scaling_dt, scene.time.safety_factor)
        resolve_gauges(s, scene.output.gauges)
        check_plausible(scene, s, force=force)  # steps (Gershgorin), memory, bond stiffness: before the Lanczos
        dt, stable = choose_time_step(scene, s)
        if scene.output.sections:
            from gdem_fracture.sampling import section_average_matrix

            section_average_matrix(s.mesh, s.cells, s.n_nodes, scene.output.section_axis, scene.output.sections)
        n_steps = int(np.ceil(scene.time.end / dt * (1 - 1e-12)))
        cost = check_plausible(scene, s, dt, n_steps, force=force, warn=None)
        return {"n_tets": s.n_tets, "n_bonds": s.n_bonds, "n_nodes": s.n_nodes, "mode": s.kind, "dt": dt,
                "dt_stable": stable.dt_stable, "limited_by": stable.describe(), "n_steps": n_steps,
                "mass_scaling": mass_info, "cost": cost}

    def run(self, t_end: float | None = None, progress: bool | None = True, *, out=None, log=None, resume: bool = False,
            overwrite: bool = False, force: bool = False, stop_after_outputs: int | None = None) -> "Results":
        """Run to ``t_end`` (default the scene's end time) into folder ``out`` (default a fresh temporary
        folder), and return its :class:`Results`. ``progress``: a progress bar on stderr (None: the scene's
        ``output.progress``). ``log``: a print-like function for the run's report
        lines (default silent). ``resume=True`` continues the run in ``out`` from its checkpoint.
        A folder holding another run's results is refused unless ``overwrite=True`` (which removes
        them, ``fields/`` included); a folder another run is writing to is always refused. ``force``: run
        beyond the plausibility limits (steps, wall time, memory, mesh size) instead of refusing.
        Raises InputError for bad input and UnstableRunError (results so far kept) for an unstable run."""
        from gdem_fracture.checkpoint import read_checkpoint
        from gdem_fracture.run import execute

        scene = self.scene
        if t_end is not None:
            scene = dataclasses.replace(scene, time=dataclasses.replace(scene.time, end=float(t_end)),
                                        document=_with_end(scene.document, float(t_end)))
        checkpoint = self.checkpoint
        if resume or checkpoint is not None:
            from gdem_fracture.resume_policy import check_resume

            if resume:
                if out is None and self.folder is None:
                    raise InputError("run(resume=True) needs the folder of the run to continue", "pass out=FOLDER")
                checkpoint = read_checkpoint(Path(out or self.folder))
            # only what cannot change the past may differ from the checkpointed scene
            check_resume(checkpoint["scenario_document"], scene.document, dt=float(checkpoint["dt"]),
                         checkpoint_time=float(checkpoint["time"]))
        if out is None:
            out = self.folder or Path(tempfile.mkdtemp(prefix=f"gdem-{scene.name}-"))
        execute(scene, Path(out), mesh=self.mesh, checkpoint=checkpoint, progress=progress, log=log,
                stop_after_outputs=stop_after_outputs, overwrite=overwrite or self.restart, recorders=self.recorders,
                force=force)
        return Results.open(out)


def _with_end(document: dict, end: float) -> dict:
    doc = json.loads(json.dumps(document, default=str))
    doc.setdefault("time", {})["end"] = end
    return doc


def _override_list(overrides) -> list[str]:
    if not overrides:
        return []
    if isinstance(overrides, dict):
        return [f"{k}={_toml_value(v)}" for k, v in overrides.items()]
    return list(overrides)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise InputError(f"override value {v!r} is not a number, text, list or table", "pass plain values")


def _check_material(m: MaterialSpec) -> None:
    for key, value in (("density", m.density), ("young_modulus", m.young_modulus)):
        if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
            raise InputError(f"material {key} must be a positive number (SI), got {value!r}",
                             "give density in kg/m^3 and young_modulus in Pa")
    if not (-1.0 < m.poisson_ratio < 0.5):
        raise InputError(f"material poisson_ratio must lie in (-1, 0.5), got {m.poisson_ratio!r}",
                         "give e.g. poisson_ratio = 0.3")


def _check_bodies(bodies) -> tuple:
    """Python ``Body`` parts checked: one InputError line per bad one."""
    out, names = [], set()
    for i, b in enumerate(bodies or ()):
        if not isinstance(b, _scene.BodySpec):
            raise InputError(f"body {i} must be a gdem_fracture.Body, got {type(b).__name__}",
                             "pass bodies=[Body(name, tets=Group('ball'), material=Material(...))]")
        if not isinstance(b.name, str) or not b.name or b.name in names or b.name == "material":
            raise InputError(f"body {i} needs a name of its own, got {b.name!r}", "give every Body a distinct name")
        names.add(b.name)
        if not isinstance(b.tets, (_scene.BoxSelector, _scene.PlaneSelector, _scene.GroupSelector)):
            raise InputError(f"body '{b.name}': tets must be a Box, Plane or Group, got {type(b.tets).__name__}",
                             "pass tets=Group('<volume group>') or Box(lo, hi)")
        if not isinstance(b.material, MaterialSpec):
            raise InputError(f"body '{b.name}': material must be a gdem_fracture.Material", "pass material=Material(...)")
        try:
            _check_material(b.material)
        except InputError as exc:
            raise InputError(f"body '{b.name}': {exc.problem}", exc.fix) from None
        out.append(b)
    return tuple(out)


def describe_scene(scene: Scenario) -> dict:
    """A JSON-able description of a scene built from Python (stored in results.h5 and checkpoints)."""
    def plain(v):
        if dataclasses.is_dataclass(v) and not isinstance(v, type):
            return {"type": type(v).__name__, **{f.name: plain(getattr(v, f.name)) for f in dataclasses.fields(v)
                                                 if f.name != "document"}}
        if isinstance(v, dict):
            return {str(k): plain(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        if isinstance(v, (str, int, float, bool)) or v is None:
            return v
        if isinstance(v, np.ndarray):
            return v.tolist()
        return getattr(v, "name", type(v).__name__)  # a law object: its name

    return {"built_from": "python", **{k: v for k, v in plain(scene).items() if k != "type"}}


# ----------------------------------------------------------------------------- results
@dataclass
class Fields:
    """One field snapshot: time (s), displacement and velocity (n_nodes, 3) of the system's nodes."""

    time: float
    displacement: np.ndarray
    velocity: np.ndarray


class Results:
    """A finished (or stopped) run read from its folder: ``summary`` (summary.json), ``series``
    (time, energies, momentum, impulse, reactions, gauges as arrays; ``names`` of reactions and
    gauges), ``sections`` (positions, axis, velocity, displacement), ``reference``, ``deletions``
    (one array per field), ``fields(i)`` and ``to_hdf5(path)``."""

    def __init__(self, path: Path, summary: dict, series: dict, names: dict, sections: dict, reference: dict,
                 deletions: dict, snapshots: list[str], attrs: dict):
        self.path, self.summary, self.series, self.names = path, summary, series, names
        self.sections, self.reference, self.deletions = sections, reference, deletions
        self._snapshots, self.attrs = snapshots, attrs

    @classmethod
    def open(cls, folder) -> "Results":
        """Read the run in ``folder`` (its results.h5 and summary.json)."""
        import h5py

        folder = Path(folder)
        h5 = folder / "results.h5"
        if not h5.is_file():
            raise InputError(f"{folder} holds no results.h5", "give the folder of a run (gdem run --out DIR)")
        summary = json.loads((folder / "summary.json").read_text()) if (folder / "summary.json").is_file() else {}
        with h5py.File(h5, "r") as f:
            series = {k: f["series"][k][()] for k in f["series"]} if "series" in f else {}
            names = {k: [str(x) for x in f["series"][k].attrs["names"]] for k in f.get("series", {})
                     if "names" in f["series"][k].attrs}
            sections = {}
            if "sections" in f:
                sections = {k: f["sections"][k][()] for k in f["sections"]}
                sections["axis"] = str(f["sections"].attrs.get("axis", "z"))
            reference = {k: f["reference"][k][()] for k in f["reference"]} if "reference" in f else {}
            deletions = {k: f["deletions"][k][()] for k in f["deletions"]} if "deletions" in f else {}
            attrs = {k: (v.item() if isinstance(v, np.generic) else v) for k, v in f.attrs.items()}
        from gdem_fracture.output.field_snapshots import snapshot_names

        snapshots = snapshot_names(folder)
        return cls(folder, summary, series, names, sections, reference, deletions, snapshots, attrs)

    @property
    def status(self) -> str:
        return self.summary.get("status") or str(self.attrs.get("status", ""))

    @property
    def errors(self) -> dict:
        """The errors against the scene's reference (summary["errors"])."""
        return self.summary.get("errors", {})

    def gauge(self, name: str) -> np.ndarray:
        """The series of the gauge called ``name`` (m)."""
        return self.series["gauges"][:, self._index("gauges", name)]

    def reaction(self, name: str) -> np.ndarray:
        """(n_out, 3) force (N) of the prescribed-velocity load called ``name`` on the body."""
        return self.series["reactions"][:, self._index("reactions", name)]

    def _index(self, kind: str, name: str) -> int:
        names = self.names.get(kind, [])
        if name not in names:
            raise KeyError(f"no {kind[:-1]} '{name}' in this run (has: {', '.join(names) or 'none'})")
        return names.index(name)

    @property
    def n_fields(self) -> int:
        return len(self._snapshots)

    def fields(self, i: int) -> Fields:
        """Field snapshot ``i`` (0-based, negative counts from the end); a run on MPI ranks wrote
        one file per rank, put back together here (the arrays of a one-process run)."""
        from gdem_fracture.output.field_snapshots import read_snapshot

        t, a = read_snapshot(self.path, self._snapshots[i])
        return Fields(t, a["displacement"], a["velocity"])

    def to_hdf5(self, path) -> Path:
        """Copy the run's results.h5 to ``path``."""
        path = Path(path)
        shutil.copyfile(self.path / "results.h5", path)
        return path

    def __repr__(self):
        return (f"Results({str(self.path)!r}, status={self.status!r}, records={len(self.series.get('time', []))}, "
                f"fields={self.n_fields})")


from gdem_fracture.recording import SeriesRecorder  # noqa: E402  (a public base class)

__all__ = ["SeriesRecorder", "Simulation", "Results", "Fields", "Bond", "BondRegion", "Material", "Model", "Time", "Output", "Reference",
           "Traction", "Velocity", "Failure", "Gauge", "RandomField", "Box", "Plane", "Group", "Constant",
           "SmoothRamp", "HalfSine", "ThesisPulse", "Table", "rod", "notched_beam", "dcb", "as_tet_mesh",
           "describe_scene", "InitialVelocity", "InitialVelocityField", "InitialRigidMotion", "Contact"]
