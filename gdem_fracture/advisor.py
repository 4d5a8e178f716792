"""Before running: what a bond stiffness K does to the wave speed, and what time step it costs.

    gdem advise SCENARIO.toml [--target-softening 0.005] [--set ...]

Bonds in series with the tets soften the assembly (thesis finding 2). For a scenario this module

1. predicts the softening E_eff / E along the body's long axis d for the scenario's bond law, two
   ways (``analysis.effective_modulus``, reference-data section 2):

   * **S formula**: E_eff / E = 1 / (1 + E C), C = sum over interior faces of
     A_f [(n.d)^4 / k_n + (n.d)^2 (1 - (n.d)^2) / k_t] / V (1/Pa); for an isotropic bond
     (k_n = k_t = K) this is S_d / K, S_d = sum A_f (n.d)^2 / V, the thesis-rod formula;
   * **static** (the better estimate, isotropic bonds only): a static solve of the bonded mesh
     under a uniaxial end traction, over the same solve of the conforming mesh
     (E_static(K) / E_static(FEM): the bond softening with the mesh's own effects divided out).
     Needs flat end faces normal to d; skipped for meshes above ``max_static_tets``.

2. computes the stable time step this K costs: the system is built and
   :func:`gdem_fracture.stable_dt.stable_time_step` called (Lanczos on M^-1 K, tets and bonds);
   the run's step is ``time.safety_factor`` x dt_stable, as ``gdem run`` uses it;

3. picks K for a target softening s (E_eff / E = 1 - s): with r(K) = 1 / (1 + a / K)
   (a = E C K for the S formula, a = K (1 / r_static - 1) from the static solve, refined once by a
   second static solve at the picked K), K_s = a (1 - s) / s, and prints the step that K costs.
   Every N/m^3 stiffness parameter named ``stiffness`` is set to K_s (other law parameters kept).

Waves travel at c0 sqrt(E_eff / E): 0.5 % softening = 0.25 % slower.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from gdem_fracture.errors import InputError

#: largest mesh (tets) for the static estimate (one sparse direct solve, 12 dofs per tet)
MAX_STATIC_TETS = 40_000
#: wall seconds of a run's plots (matplotlib: the run's figures; the default scenario's took 0.7 s
#: on the idle development machine, 2 s on the busy one: wall time with and without [output] plots)
PLOTS_SECONDS = 1.0


@dataclass
class KOption:
    """One bond stiffness and what it costs."""

    K: float  # N/m^3 (normal stiffness of the law)
    multiple: float  # K / (E / 1 mm)
    softening_S: float  # predicted E_eff / E, S formula
    softening_static: float | None  # predicted E_eff / E, static solve (None: not computed)
    dt_stable: float  # s
    dt: float  # s, safety_factor x dt_stable
    limiting_part: str
    steps: int  # to the scenario's end time
    seconds: float  # estimated loop time (steps and output steps, as gdem run takes them, its thread count)
    wall_seconds: float | None = None  # predicted wall time of gdem run (summary.json wall_time_s)

    @property
    def softening(self) -> float:
        """The better prediction of E_eff / E (static when available)."""
        return self.softening_static if self.softening_static is not None else self.softening_S

    @property
    def speed_change(self) -> float:
        return math.sqrt(self.softening) - 1.0


@dataclass
class Advice:
    scenario: str
    mode: str
    law: str
    n_tets: int
    n_bonds: int
    axis: str
    S_axis: float  # 1/m
    young_modulus: float
    safety_factor: float
    t_end: float
    ns_per_tet_step: float  # measured full step as gdem run takes it (fused when it qualifies, its threads)
    current: KOption | None
    target_softening: float
    recommended: KOption | None
    notes: list[str] = field(default_factory=list)
    threads: int = 1
    setup_seconds: float = 0.0  # measured: mesh (cache or gmsh), system, stable step (what gdem run does first)
    output_seconds: float = 0.0  # measured overhead of one output step (energies, ledger, sections)
    finish_seconds: float = 0.0  # field snapshots (measured) and plots (PLOTS_SECONDS)


def bond_compliance(points, tets, kn: float, kt: float, axis: int) -> float:
    """C (1/Pa) of the S formula generalised to k_n != k_t: 1/E_eff = 1/E + C (see module doc)."""
    from gdem_fracture.analysis.effective_modulus import _face_area_normal, _tet_volumes, interior_faces

    faces, _ = interior_faces(tets)
    A, n = _face_area_normal(points, faces)
    c2 = n[:, axis] ** 2
    V = _tet_volumes(points, tets).sum()
    return float(np.sum(A * (c2 * c2 / kn + c2 * (1.0 - c2) / kt)) / V)


def _stiffness_override(law, params: dict, K: float) -> str:
    if "stiffness" not in params:
        raise InputError(f"the advisor needs a bond law with a 'stiffness' parameter; '{law.name}' has "
                         f"{', '.join(params)}", "use a law with a stiffness parameter, or set the stiffness yourself")
    return f"bond.stiffness={K!r}"


def step_seconds(system, scenario, dt: float, steps: int | None = None, as_run: bool = False) -> float:
    """Measured wall seconds of one full explicit step (forces, loads, Verlet, ledger) on this thread.

    Times ``steps`` steps of a fresh integrator with the scenario's loads after a short warm-up
    (kernels are compiled or loaded from numba's cache by then). ``as_run``: the steps as
    ``gdem run`` takes them -- ``advance_to`` (the fused step when the scene qualifies), the
    scenario's damping and the run's thread count -- instead of one ``step()`` at a time.
    """
    return _run_costs(system, scenario, dt, steps, outputs=0)[0] if as_run else _staged_step(system, scenario, dt, steps)


def _staged_step(system, scenario, dt, steps):
    from gdem_fracture.integrator import ExplicitIntegrator
    from gdem_fracture.loads.nodal import resolve_loads

    tractions, velocities = resolve_loads(system, scenario.loads)
    integ = ExplicitIntegrator(system, tractions, velocities, dt)
    for _ in range(5):
        integ.step()
    steps = steps or max(20, min(400, int(4e6 / max(system.n_tets, 1))))
    t0 = time.perf_counter()
    for _ in range(steps):
        integ.step()
    return (time.perf_counter() - t0) / steps


def _run_costs(system, scenario, dt, steps=None, outputs: int | None = None) -> tuple[float, float, int]:
    """(seconds per step, seconds of one output step's overhead, threads), measured as gdem run
    takes them: ``advance_to`` over whole output intervals with the run's thread count, then what
    the run does at an output step (ledger, sections). The system is used on a copy of its
    masses and law state (kernels are warm afterwards)."""
    import numba

    from gdem_fracture.integrator import ExplicitIntegrator
    from gdem_fracture.kernels import threads_for
    from gdem_fracture.loads.nodal import resolve_loads

    tractions, velocities = resolve_loads(system, scenario.loads)
    threads = threads_for(system.n_tets)
    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    history = {k: np.copy(v) for k, v in system.history().items()}
    try:
        integ = ExplicitIntegrator(system, tractions, velocities, dt, damping=scenario.model.damping)
        integ.advance_to(5 * dt)
        steps = steps or max(50, min(2000, int(4e6 / max(system.n_tets, 1))))
        t0 = time.perf_counter()
        integ.advance_to(integ.state.time + (steps + 0.25) * dt)
        per_step = (time.perf_counter() - t0) / steps
        overhead = 0.0
        k = max(1, int(round(scenario.time.output_interval / dt)))
        if outputs is None:  # about half a second of output intervals, 3 to 20 of them
            outputs = max(3, min(20, int(0.5 / max(k * per_step + 1e-3, 1e-9))))
        if outputs:
            sampler = None
            spec = scenario.output
            if spec.sections:
                from gdem_fracture.sampling import section_average_matrix

                sampler = section_average_matrix(system.mesh, system.cells, system.n_nodes, spec.section_axis,
                                                 list(spec.sections))
            t0 = time.perf_counter()
            for _ in range(outputs):
                integ.advance_to(integ.state.time + (k + 0.25) * dt)
                integ.measure()
                integ.reactions()
                if sampler is not None:
                    _ = (sampler @ integ.state.v.T, sampler @ integ.state.u.T)
            overhead = max(0.0, (time.perf_counter() - t0) / outputs - k * per_step)
    finally:
        numba.set_num_threads(before)
        system.restore_history(history)
    return per_step, overhead, threads


def _snapshot_seconds(system) -> float:
    """Measured wall seconds of one field snapshot (fields/NNNNN.h5 and fields.xdmf) of ``system``."""
    import tempfile
    from pathlib import Path

    from gdem_fracture.output.results_file import write_field_snapshot
    from gdem_fracture.output.xdmf import write_xdmf

    u = np.zeros((3, system.n_nodes))
    with tempfile.TemporaryDirectory(prefix="gdem-advise-") as tmp:
        t0 = time.perf_counter()
        name = write_field_snapshot(Path(tmp), 0, 0.0, u, u)
        write_xdmf(Path(tmp) / "fields.xdmf", "results.h5", system.n_nodes, system.n_tets, [(0.0, name)])
        return time.perf_counter() - t0


def advise(path, overrides=(), target_softening: float = 0.005, static: bool = True, log=print,
           max_static_tets: int = MAX_STATIC_TETS) -> Advice:
    """Predict softening and step cost of the scenario's K and pick K for ``target_softening``."""
    from gdem_fracture.analysis.effective_modulus import static_effective_modulus
    from gdem_fracture.mesh.quality import mesh_quality
    from gdem_fracture.model_builder import bond_law, build_mesh, build_system
    from gdem_fracture.scenario import load_scenario
    from gdem_fracture.stable_dt import stable_time_step

    if not (0.0 < target_softening < 1.0):
        raise InputError(f"target softening must lie in (0, 1), got {target_softening:g}",
                         "give e.g. --target-softening 0.005 for 0.5 %")
    overrides = list(overrides)
    sc = load_scenario(path, overrides)
    t_setup = time.perf_counter()
    mesh = build_mesh(sc)
    q = mesh_quality(mesh)
    axis = "xyz".index(q["axis"])
    E, nu = sc.material.young_modulus, sc.material.poisson_ratio
    safety, t_end = sc.time.safety_factor, sc.time.end
    notes: list[str] = []
    if sc.time.dt is not None:
        notes.append(f"the scenario fixes dt = {sc.time.dt:g} s; the options below use the automatic step "
                     f"({safety:g} x dt_stable)")
    system = build_system(sc, mesh)
    import numba

    from gdem_fracture.kernels import threads_for

    numba.set_num_threads(threads_for(system.n_tets))  # as gdem run (the stable step's kernels too)
    if sc.time.mass_scaling_dt:  # as gdem run does (the step and its cost change with the masses)
        from gdem_fracture.stable_dt import mass_scaling

        mass_scaling(system, sc.time.mass_scaling_dt, safety)
    t_setup = time.perf_counter() - t_setup  # + the stable step of the scenario's K, below
    cost = {}
    n_out = int(round(t_end / sc.time.output_interval))
    spec_out = sc.output
    field_every = int(round(spec_out.field_interval / sc.time.output_interval)) if spec_out.field_interval > 0 else 0
    n_fields = n_out // field_every if field_every else 0

    def option_for(system_k, K, soft_S, soft_static) -> KOption:
        t0 = time.perf_counter()
        st = stable_time_step(system_k)
        t_stable = time.perf_counter() - t0
        dt = safety * st.dt_stable
        steps = int(math.ceil(t_end / dt))
        # the step gdem run takes: the scenario's dt (for its own K), or the automatic one shortened
        # to whole steps per output interval
        dt_run = sc.time.dt if sc.time.dt is not None and "step" not in cost else \
            sc.time.output_interval / math.ceil(sc.time.output_interval / dt * (1.0 - 1e-12))
        steps_run = int(math.ceil(t_end / dt_run * (1 - 1e-12)))
        if "step" not in cost:  # the step cost does not depend on K
            cost["step"], cost["output"], cost["threads"] = _run_costs(system_k, sc, dt_run)
            cost["setup"] = t_setup + t_stable
            cost["finish"] = n_fields * _snapshot_seconds(system_k) + (PLOTS_SECONDS if spec_out.plots else 0.0)
        loop = steps_run * cost["step"] + n_out * cost["output"]
        return KOption(K=K, multiple=K * 1.0e-3 / E, softening_S=soft_S, softening_static=soft_static,
                       dt_stable=st.dt_stable, dt=dt, limiting_part=st.limiting_part, steps=steps,
                       seconds=loop, wall_seconds=cost["setup"] + loop + cost["finish"])

    def timing():
        return dict(threads=cost["threads"], setup_seconds=cost["setup"], output_seconds=cost["output"],
                    finish_seconds=cost["finish"])

    if system.kind == "continuum":
        opt = option_for(system, math.inf, 1.0, 1.0)
        notes.append("continuum mode: shared nodes and no bonds, so no bond softening")
        return Advice(sc.name, "continuum", "-", system.n_tets, 0, q["axis"], 0.0, E, safety, t_end,
                      cost["step"] / system.n_tets * 1e9, opt, target_softening, None, notes, **timing())

    law = bond_law(sc)
    params = dict(law.parameter_values(sc.bond.parameters))
    if sc.bond.fields:
        notes.append("per-bond random fields are replaced by their maximum for these predictions")
        params.update({k: float(np.max(system.law_parameters[k])) for k in sc.bond.fields})
    kn, kt = (float(x) for x in law.elastic_stiffness(params))
    C = bond_compliance(mesh.points, mesh.tets, kn, kt, axis)
    S_d = C * kn if kn == kt else float("nan")
    soft_S = 1.0 / (1.0 + E * C)
    use_static = static and kn == kt and mesh.n_tets <= max_static_tets
    if static and not use_static:
        notes.append("static estimate skipped (" + ("anisotropic bond" if kn != kt else
                                                    f"more than {max_static_tets} tets") + "): S formula only")
    soft_static = None
    E_fem = None
    if use_static:
        try:
            E_fem = static_effective_modulus(mesh.points, mesh.tets, E, nu, None, axis=axis)
            soft_static = static_effective_modulus(mesh.points, mesh.tets, E, nu, kn, axis=axis) / E_fem
        except ValueError as exc:  # no flat ends normal to the axis
            notes.append(f"static estimate not possible ({exc}): S formula only")
            use_static = False
    current = option_for(system, kn, soft_S, soft_static)

    # pick K for the target: r(K) = 1 / (1 + a / K), a from the better estimate
    s = float(target_softening)
    if soft_static is not None:
        a = kn * (1.0 / soft_static - 1.0)
        K_t = a * (1.0 - s) / s
        r_t = static_effective_modulus(mesh.points, mesh.tets, E, nu, K_t, axis=axis) / E_fem
        a = K_t * (1.0 / r_t - 1.0)  # one refinement (a depends weakly on K)
        K_t = a * (1.0 - s) / s
        r_t = static_effective_modulus(mesh.points, mesh.tets, E, nu, K_t, axis=axis) / E_fem
    else:
        K_t = E * C * kn * (1.0 - s) / s
        r_t = None
    scale = K_t / kn
    C_t = C / scale  # every stiffness scales with K
    sc_t = load_scenario(path, overrides + [_stiffness_override(law, params, K_t)])
    system_t = build_system(sc_t, mesh)
    if sc.time.mass_scaling_dt:
        from gdem_fracture.stable_dt import mass_scaling

        mass_scaling(system_t, sc.time.mass_scaling_dt, safety)
    recommended = option_for(system_t, K_t, 1.0 / (1.0 + E * C_t), r_t)
    return Advice(sc.name, "particles", law.name, system.n_tets, system.n_bonds, q["axis"], S_d, E, safety, t_end,
                  cost["step"] / system.n_tets * 1e9, current, s, recommended, notes, **timing())


def format_advice(a: Advice) -> str:
    """Human-readable summary (what ``gdem advise`` prints)."""
    L = []
    def cost_line(o: KOption) -> str:
        return (f"      loop about {o.seconds:.3g} s ({a.ns_per_tet_step:.3g} ns per tet-step measured on "
                f"{a.threads} thread(s), {1e3 * a.output_seconds:.3g} ms per output step); predicted wall time of "
                f"gdem run {o.wall_seconds:.3g} s (setup {a.setup_seconds:.2g} s, snapshots and plots "
                f"{a.finish_seconds:.2g} s)")

    if a.mode == "continuum":
        c = a.current
        L.append(f"{a.scenario}: {a.n_tets} tets, continuum mode (no bonds, no softening)")
        L.append(f"  dt_stable = {c.dt_stable:.4g} s, dt = {c.dt:.4g} s ({a.safety_factor:g} x): {c.steps} steps "
                 f"to t = {a.t_end:g} s")
        L.append(cost_line(c))
        L += [f"  note: {n}" for n in a.notes]
        return "\n".join(L)
    L.append(f"{a.scenario}: {a.n_tets} tets, {a.n_bonds} bonds ({a.law}), long axis {a.axis}, "
             f"S_{a.axis}{a.axis} = {a.S_axis:.1f} 1/m, E = {a.young_modulus:.4g} Pa")
    L.append("  softening E_eff/E = 1/(1 + E S/K) (S formula) and by a static solve of the bonded mesh; "
             "waves travel at c0 sqrt(E_eff/E)")

    def block(title, o: KOption):
        st = "-" if o.softening_static is None else f"{o.softening_static:.5f}"
        L.append(f"  {title}: K = {o.K:.4g} N/m^3 = {o.multiple:.4g} E/mm")
        L.append(f"      E_eff/E = {o.softening_S:.5f} (S formula), {st} (static): softening "
                 f"{100 * (1 - o.softening):.3f} %, waves {100 * -o.speed_change:.3f} % slower")
        L.append(f"      dt_stable = {o.dt_stable:.4g} s (set by the {o.limiting_part}), dt = {o.dt:.4g} s "
                 f"({a.safety_factor:g} x): {o.steps} steps to t = {a.t_end:g} s")
        L.append(cost_line(o))

    block("this scenario", a.current)
    if a.recommended is not None:
        block(f"for {100 * a.target_softening:g} % softening", a.recommended)
        r = a.recommended.steps / a.current.steps
        L.append(f"      = {r:.3g} x the steps of the scenario's K "
                 f"(set it with --set bond.stiffness={a.recommended.K:.4g})")
    L += [f"  note: {n}" for n in a.notes]
    return "\n".join(L)
