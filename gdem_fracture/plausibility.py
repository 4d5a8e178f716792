"""Plausibility before cost: refuse a scenario that would run for years, need more memory than
the machine has, or whose bond stiffness is a unit mistake -- before it allocates anything big.

``gdem check`` and ``gdem run`` call :func:`check_plausible` at up to three points, each with
what is known by then:

1. the scenario alone (before the mesh is built): a generator asked for ``max_tets`` or more
   (``[mesh] n_tets``, or estimated from the element size), a user ``[time] dt`` whose step count
   ``end / dt`` is beyond ``max_steps``;
2. the built system, before the stable-step Lanczos: the step count from the Gershgorin bound
   of the step (cheap, O(n); the step the run takes is ``safety_factor`` x the Lanczos limit,
   which is 1x to 2x the bound, so the bound's count halved is a safe lower estimate), the peak
   memory (system arrays + the Lanczos basis, 40 vectors of 3 N doubles), the wall time, and the
   bond stiffness (particles mode): K at or below 1e-6 E per metre is refused (the thesis unit
   trap: 72800 N/mm^3 read as 72800 N/m^3, docs/units.md), a predicted softening E_eff / E below
   0.99 (the S formula of ``gdem_fracture.advisor``) is a warning;
3. the chosen step (after the Lanczos, or from a checkpoint): the exact step count, wall time.

Refusals are :class:`~gdem_fracture.errors.InputError` (one line with the fix, exit code 2);
``force=True`` (``--force``) turns each into a warning.

Limits (defaults; environment variables override them, ``limits=Limits(...)`` too):

* ``max_steps`` = 1e9 steps (``GDEM_MAX_STEPS``);
* ``max_wall_s`` = 7 days of estimated wall time (``GDEM_MAX_WALL_HOURS``, in hours);
* ``max_tets`` = 1e7 tets asked of a mesh generator (``GDEM_MAX_TETS``);
* ``max_memory_bytes`` = the RAM available now (``os.sysconf``, or /proc/meminfo's MemAvailable
  when larger) (``GDEM_MAX_MEMORY_GB``, in GB).

Wall time comes from this machine's measured cost of a tet-step (:func:`ns_per_tet_step`): a
timed run of the real fused kernel (3 x 300 steps of a 1536-tet bonded box with a traction load,
one thread, by the thread's CPU clock, ~0.1 s) done once per machine (delete the file to measure again) and stored in the mesh cache's folder
(``gdem_fracture.mesh.cache.cache_dir``: ``step-cost-<machine>.json``; re-measured when
missing, unreadable, or the machine, package or numba version differ; measured per process
when the cache is off). :func:`estimate_cost` scales it by the step's path (fused,
staged, general law kernel, continuum: ratios measured against the fused step on the
development machine, :data:`PATH_FACTORS`), by the mesh size (cache effects,
:data:`SIZE_FACTORS`, docs/performance.md) and by the thread count.
"""
from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import platform
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gdem_fracture.errors import InputError

#: bump when the calibration run or the stored layout changes: old figures are then re-measured
CALIBRATION_FORMAT = 2
DEFAULT_MAX_STEPS = 1.0e9
DEFAULT_MAX_WALL_S = 7 * 86400.0
DEFAULT_MAX_TETS = 10_000_000
#: beyond this many steps a run is refused even with --force (the time grid and the step arrays break down)
HARD_MAX_STEPS = 1.0e15
#: K at or below this many E per metre is refused (the thesis unit trap lands on 1e-6 exactly)
MIN_STIFFNESS_E_PER_M = 1.0e-6
#: predicted E_eff / E below this is warned about (the bonds soften the body by more than 1 %)
MIN_SOFTENING = 0.99

#: cost of a tet-step on each path relative to the fused linear step (the calibrated one),
#: measured on the development machine (1536-tet box, 1 thread): staged linear 106 / 67 ns,
#: continuum co-rotated 53 / 67, continuum small strain 25 / 67; the general law kernel (laws
#: with history, failure, per-bond parameters) 170 - 450 ns in the fracture benchmarks
#: (docs/fracture-benchmarks.md, e.g. the DCB: 1161 s for 733580 steps of 5556 tets), 554 / 67 for
#: the bilinear law with its criterion on the box: 4.5 x
PATH_FACTORS = {"particles_fused": 1.0, "particles_staged": 1.6, "particles_general": 4.5,
                "continuum_corotational": 0.8, "continuum_small_strain": 0.4,
                # the continuum's co-rotated tets + their stresses + the insertion check of ~2 faces per tet
                # (an estimate from its parts, not yet calibrated: benchmarks/adaptive_pulled_bar.py)
                "adaptive": 1.6}
#: (tets, factor): the fused step per tet on larger meshes, against ~1e4 tets (caches; from
#: docs/performance.md: 55 ns at 8k, 77 at 1e5, 123 at 1e6); log-linear between, extrapolated
SIZE_FACTORS = ((1.0e4, 1.0), (1.0e5, 1.4), (1.0e6, 2.2))
#: second and further threads each add this much of one thread's speed (measured 1.6 - 2.1 on 2)
THREAD_GAIN = 0.6
#: Lanczos basis of the stable-step estimate (``stable_dt``: ncv = 40) in vectors of 3 N doubles
LANCZOS_VECTORS = 40
#: bytes held per tet when only counts are known (docs/performance.md: 870 - 980 B for particles)
BYTES_PER_TET = {"particles": 1000.0, "continuum": 450.0,
                 "adaptive": 1300.0}  # + ~2 candidate faces per tet: frame, margin, law state (old and new)
#: tets per h^3 of a 3-D gmsh mesh of element size h (rod: 5.0 at h = 4 mm, 4.8 at 2 mm), and per
#: h^2 of profile and layer of a layered one (2.31 triangles per h^2, 3 tets per prism; DCB: 1.03x)
TETS_PER_H3 = 5.0
TETS_PER_H2_LAYER = 6.9

_CAL_TETS = (4, 4, 16)  # cells of the calibration box (6 tets each: 1536 tets)
_CAL_STEPS = 300


# ----------------------------------------------------------------------------- limits
@dataclass(frozen=True)
class Limits:
    max_steps: float = DEFAULT_MAX_STEPS
    max_wall_s: float = DEFAULT_MAX_WALL_S
    max_tets: int = DEFAULT_MAX_TETS
    max_memory_bytes: float | None = None  # None: the RAM available now

    @classmethod
    def from_env(cls, **given) -> "Limits":
        """The defaults, overridden by GDEM_MAX_STEPS / _WALL_HOURS / _TETS / _MEMORY_GB, then by ``given``."""
        values = {}
        for name, env, scale in (("max_steps", "GDEM_MAX_STEPS", 1.0), ("max_wall_s", "GDEM_MAX_WALL_HOURS", 3600.0),
                                 ("max_tets", "GDEM_MAX_TETS", 1.0), ("max_memory_bytes", "GDEM_MAX_MEMORY_GB", 1e9)):
            text = os.environ.get(env, "").strip()
            if text:
                try:
                    v = float(text) * scale
                except ValueError:
                    raise InputError(f"environment variable {env} = {text!r} is not a number",
                                     f"set {env} to a number or unset it") from None
                if not v > 0:
                    raise InputError(f"environment variable {env} = {text!r} must be positive",
                                     f"set {env} to a positive number or unset it")
                values[name] = int(v) if name == "max_tets" else v
        values.update({k: v for k, v in given.items() if v is not None})
        return cls(**values)

    def memory(self) -> float:
        return self.max_memory_bytes if self.max_memory_bytes is not None else available_memory()


def available_memory() -> float:
    """Bytes of RAM available now: os.sysconf's free pages, or /proc/meminfo's MemAvailable
    (free + reclaimable cache) when that is larger; inf if neither is known."""
    best = 0.0
    try:
        best = float(os.sysconf("SC_AVPHYS_PAGES")) * float(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        pass
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    best = max(best, float(line.split()[1]) * 1024.0)
                    break
    except OSError:
        pass
    return best if best > 0 else math.inf


# ----------------------------------------------------------------------------- the measured step cost
def _machine_key() -> str:
    import numba

    import gdem_fracture

    cpu = platform.processor()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), cpu)
    except OSError:
        pass
    doc = [CALIBRATION_FORMAT, platform.node(), platform.machine(), cpu, os.cpu_count(), numba.__version__,
           gdem_fracture.__version__, sys.version_info[:2]]
    return hashlib.sha256(json.dumps(doc, default=str).encode()).hexdigest()[:16]


def calibration_path() -> Path | None:
    """Where this machine's step cost is stored (the mesh cache's folder), None when caching is off."""
    from gdem_fracture.mesh.cache import cache_dir

    folder = cache_dir()
    return None if folder is None else folder / f"step-cost-{_machine_key()}.json"


def measure_ns_per_tet_step(steps: int = _CAL_STEPS) -> float:
    """ns per tet-step of the fused step on this machine, one thread: a bonded 1536-tet box (the
    thesis material and bond, K = 100 E/mm) under a constant end traction, ``steps`` steps timed
    after a warm-up by the thread's CPU clock, best of three (kernels come from numba's cache
    after the first time). An idle machine's figure: a busy one runs slower by the wall clock."""
    import numba

    import constitutive
    from gdem_fracture.integrator import ExplicitIntegrator
    from gdem_fracture.loads.nodal import resolve_loads
    from gdem_fracture.mesh.box import structured_box
    from gdem_fracture.scene import Constant, MaterialSpec, PlaneSelector, TractionLoad
    from gdem_fracture.systems import ParticleSystem

    nx, ny, nz = _CAL_TETS
    mesh = structured_box(_CAL_TETS, (0.002 * nx, 0.002 * ny, 0.002 * nz))
    material = MaterialSpec(density=2789.0, young_modulus=72.8e9, poisson_ratio=0.33)
    system = ParticleSystem(mesh, material, constitutive.get_law("linear_elastic"), {"stiffness": 7.28e15})
    load = TractionLoad(faces=PlaneSelector((0.0, 0.0, 0.002 * nz), (0.0, 0.0, 1.0), 1e-9), direction=(0.0, 0.0, -1.0),
                        time_function=Constant(1.0e5), name="calibration")
    tractions, velocities = resolve_loads(system, [load])
    dt = 1.0e-9  # far below this box's stable step (~4e-9 s)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        integ = ExplicitIntegrator(system, tractions, velocities, dt)
        integ.advance_to(20 * dt)
        best = math.inf
        for _ in range(3):
            t0, c0 = time.perf_counter(), time.thread_time()
            integ.advance_to(integ.state.time + steps * dt)
            wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
            # the thread's CPU time (one thread: the work runs in this thread), which a busy machine
            # disturbs less than the wall clock; the wall clock if the work ran elsewhere
            best = min(best, cpu if cpu > 0.05 * wall else wall)
    finally:
        numba.set_num_threads(threads)
    return best / steps / system.n_tets * 1e9


@functools.lru_cache(maxsize=1)
def ns_per_tet_step() -> float:
    """This machine's measured ns per tet-step of the fused step (one thread): from the cache
    file when it holds this machine's figure, else measured now and stored (atomically)."""
    path = calibration_path()
    key = _machine_key()
    if path is not None:
        try:
            doc = json.loads(path.read_text())
            if doc.get("key") == key and float(doc["ns_per_tet_step"]) > 0:
                return float(doc["ns_per_tet_step"])
        except (OSError, ValueError, KeyError, TypeError):
            pass
    ns = measure_ns_per_tet_step()
    if path is not None:
        tmp = None
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=".step-cost.", suffix=".tmp", dir=path.parent)
            with os.fdopen(fd, "w") as f:
                json.dump({"key": key, "ns_per_tet_step": ns, "measured": time.strftime("%Y-%m-%dT%H:%M:%S"),
                           "host": platform.node(), "tets": 6 * int(np.prod(_CAL_TETS)), "steps": _CAL_STEPS}, f)
            os.replace(tmp, path)
        except OSError:  # a read-only cache only costs a re-measurement next time
            if tmp is not None:
                try:
                    os.unlink(tmp)
                except OSError:
                    pass
    return ns


# ----------------------------------------------------------------------------- cost estimate
def step_path(system, velocities=(), damping: float = 0.0) -> str:
    """Which step the run takes for ``system`` (a key of :data:`PATH_FACTORS`)."""
    if system.kind == "continuum":
        return "continuum_corotational" if system.corotational else "continuum_small_strain"
    if system.kind == "adaptive":
        return "adaptive"
    from gdem_fracture.kernels.fused import qualifies

    if qualifies(system, list(velocities), damping):
        return "particles_fused"
    return "particles_staged" if getattr(system, "_fast", None) is not None else "particles_general"


def size_factor(n_tets: float) -> float:
    x = [math.log10(n) for n, _ in SIZE_FACTORS]
    y = [f for _, f in SIZE_FACTORS]
    lx = math.log10(max(float(n_tets), 1.0))
    if lx <= x[0]:
        return y[0]
    if lx >= x[-1]:
        return y[-1] + (y[-1] - y[-2]) / (x[-1] - x[-2]) * (lx - x[-1])
    return float(np.interp(lx, x, y))


def _array_bytes(obj, seen: set, depth: int = 0) -> int:
    """Bytes of the numpy arrays reachable from ``obj`` (engine objects, dataclasses, containers)."""
    if isinstance(obj, np.ndarray):
        base = obj if obj.base is None else obj.base
        if id(base) in seen:
            return 0
        seen.add(id(base))
        return int(base.nbytes) if isinstance(base, np.ndarray) else int(obj.nbytes)
    if depth > 4 or id(obj) in seen:
        return 0
    if isinstance(obj, dict):
        seen.add(id(obj))
        return sum(_array_bytes(v, seen, depth + 1) for v in obj.values())
    if isinstance(obj, (list, tuple)):
        seen.add(id(obj))
        return sum(_array_bytes(v, seen, depth + 1) for v in obj)
    if type(obj).__module__.startswith("gdem_fracture") and hasattr(obj, "__dict__"):
        seen.add(id(obj))
        return sum(_array_bytes(v, seen, depth + 1) for v in vars(obj).values())
    return 0


def _counts(system_or_counts) -> dict:
    if isinstance(system_or_counts, dict):
        c = dict(system_or_counts)
        kind = c.setdefault("kind", "particles")
        T = int(c["n_tets"])
        c.setdefault("n_nodes", 4 * T if kind == "particles" else max(T // 5, 4))
        c.setdefault("n_bonds", 2 * T if kind == "particles" else 0)
        c.setdefault("path", {"particles": "particles_fused", "adaptive": "adaptive"}.get(kind, "continuum_corotational"))
        c.setdefault("held_bytes", BYTES_PER_TET[kind] * T)
        return c
    s = system_or_counts
    return {"kind": s.kind, "n_tets": s.n_tets, "n_nodes": s.n_nodes, "n_bonds": s.n_bonds, "path": step_path(s),
            "held_bytes": float(_array_bytes(s, set()))}


def estimate_cost(system_or_counts, n_steps, *, path: str | None = None, threads: int | None = None,
                  lanczos: bool = False) -> dict:
    """Estimated wall seconds and memory of ``n_steps`` steps of a system (or of counts
    ``{"n_tets", "kind", ["n_nodes", "n_bonds", "path"]}``) on this machine.

    seconds = n_steps x n_tets x (measured ns per tet-step) x path factor x size factor / thread
    gain (output steps, snapshots and plots not included: see ``advisor`` for a whole run).
    memory: the system's arrays (their sizes; per-tet figures for counts) + the integrator's
    (u, v, f and the inverse mass: 80 B per node) + the fused step's spare buffers (48 B per
    node); ``lanczos``: the peak while the stable step is estimated (40 vectors of 3 N doubles)."""
    from gdem_fracture.kernels import threads_for

    c = _counts(system_or_counts)
    path = path or c["path"]
    T, N = int(c["n_tets"]), int(c["n_nodes"])
    threads = threads or threads_for(T)
    gain = 1.0 + THREAD_GAIN * (threads - 1)
    base = ns_per_tet_step()
    ns = base * PATH_FACTORS[path] * size_factor(T) / gain
    steps = float(n_steps)
    seconds = steps * T * ns * 1e-9
    run_bytes = c["held_bytes"] + 128.0 * N
    lanczos_bytes = c["held_bytes"] + LANCZOS_VECTORS * 3 * N * 8.0
    return {"n_steps": steps, "n_tets": T, "n_nodes": N, "n_bonds": int(c["n_bonds"]), "kind": c["kind"],
            "path": path, "threads": threads, "ns_per_tet_step_measured": base, "ns_per_tet_step": ns,
            "seconds": seconds, "memory_bytes": run_bytes,
            "peak_memory_bytes": max(run_bytes, lanczos_bytes) if lanczos else run_bytes}


# ----------------------------------------------------------------------------- the mesh generator target
def mesh_target(spec) -> tuple[float, str] | None:
    """(tets, how) a generator is asked for -- the rod's n_tets, or an estimate from the element
    sizes -- or None for a mesh file or a mesh given from Python."""
    gen = getattr(spec, "generator", "file")
    if gen == "file":
        return None
    if gen == "rod":
        if spec.n_tets is not None:
            return float(spec.n_tets), "[mesh] n_tets"
        if spec.element_size:
            v = math.pi * 0.25 * spec.diameter ** 2 * spec.length
            return TETS_PER_H3 * v / spec.element_size ** 3, f"estimated from [mesh] element_size = {spec.element_size:g} m"
        return None
    import inspect

    from gdem_fracture.mesh import MESH_BUILDERS

    if gen not in MESH_BUILDERS:
        return None
    import importlib

    module, fn = MESH_BUILDERS[gen]
    sig = inspect.signature(getattr(importlib.import_module(module), fn))
    a = {k: p.default for k, p in sig.parameters.items() if p.default is not inspect.Parameter.empty}
    a.update(spec.builder_args)
    try:
        if gen == "notched_beam":
            length, height, width = a["span"] + 2 * a["overhang"], a["depth"], a["thickness"]
            layers = a.get("layers_through_thickness")
            es, bs, bw = a["element_size"], a["band_size"], a["band_width"]
            regions = [(min(bw, length) / length, bs), (min(2 * bw, length) / length, 0.5 * (es + bs))]
            regions.append((max(0.0, 1.0 - sum(f for f, _ in regions)), es))
        elif gen == "dcb":
            length, height, width = a["length"], 2 * a["arm_thickness"], a["width"]
            layers = a.get("layers_through_width")
            es = a["element_size"] or a["arm_thickness"] / 3.0
            regions = [(1.0, es)]
        else:
            return None
        if layers:
            n = sum(TETS_PER_H2_LAYER * int(layers) * f * length * height / h ** 2 for f, h in regions)
        else:
            n = sum(TETS_PER_H3 * f * length * height * width / h ** 3 for f, h in regions)
    except (KeyError, TypeError, ZeroDivisionError):
        return None
    return n, "estimated from the [mesh] element sizes"


# ----------------------------------------------------------------------------- the check
def print_warning(message: str) -> None:
    print(f"gdem: warning: {message}", file=sys.stderr)


def gershgorin_dt(system) -> float:
    """The Gershgorin bound of the stable step (s; <= the Lanczos limit), without the Lanczos."""
    from gdem_fracture.stable_dt import _bond_row_sums, _shared_row_sums, _tet_row_sums

    tet_rows = _shared_row_sums(system, _tet_row_sums(system))
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        w2 = float(np.max((tet_rows + _bond_row_sums(system)[None, :]).max(axis=0) / system.mass))
        return 2.0 / math.sqrt(w2) if math.isfinite(w2) and w2 > 0 else 0.0


def _bond_k(system) -> float:
    params = {k: float(np.median(v)) for k, v in system.law_parameters.items()}
    return max(float(x) for x in system.law.elastic_stiffness(params))


def _steps_text(n: float) -> str:
    return "infinitely many" if not math.isfinite(n) else (f"{n:.3g}" if n >= 1e6 else f"{int(round(n))}")


def _duration(s: float) -> str:
    if not math.isfinite(s):
        return "forever"
    for unit, size in (("years", 365.25 * 86400), ("days", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if s >= size:
            return f"{s / size:.3g} {unit}"
    return f"{s:.3g} s"


def _gb(b: float) -> str:
    return f"{b / 1e9:.3g} GB"


def bond_softening(system, axis: int | None = None) -> tuple[float, float, float, str]:
    """(E_eff / E by the S formula along the body's long axis, k_n, k_t, axis name) of a particle
    system, with the law's elastic stiffness at the bonds' typical (median) parameters."""
    params = {k: float(np.median(v)) for k, v in system.law_parameters.items()}
    kn, kt = (float(x) for x in system.law.elastic_stiffness(params))
    b = system.assembly.bonds
    pts = system.mesh.points
    if axis is None:
        axis = int(np.argmax(pts.max(axis=0) - pts.min(axis=0)))
    live = system.active != 0
    c2 = b.normal[live, axis] ** 2
    V = float(system.geometry.volume.sum())
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        C = float(np.sum(b.area[live] * (c2 * c2 / kn + c2 * (1.0 - c2) / kt)) / V)
        soft = 1.0 / (1.0 + system.material.young_modulus * C)
    return soft, kn, kt, "xyz"[axis]


def _stiffness_findings(scenario, system) -> tuple[list, list]:
    """(refusals, warnings) about the bond stiffness of a particle system."""
    if system is None or system.kind != "particles" or system.n_bonds == 0:
        return [], []
    E = system.material.young_modulus
    soft, kn, kt, axis = bond_softening(system)
    K = min(kn, kt)
    per_mm = K * 1.0e-3 / E
    trap = ("the unit trap (docs/units.md): the thesis's bond_stiffness = 72800 is N/mm^3 = 7.28e13 N/m^3 = E/(1 mm) "
            "and its 'K = n x E' means n E/(1 mm); 72800 read as N/m^3 is 1e9 times too soft, E per metre 1000 times")
    refusals, warnings = [], []
    if K <= MIN_STIFFNESS_E_PER_M * E * (1.0 + 1e-9):
        refusals.append((f"[bond] stiffness K = {K:.4g} N/m^3 = {K / E:.3g} E per metre ({per_mm:.3g} E/mm) is "
                         f"implausibly soft (at most {MIN_STIFFNESS_E_PER_M:g} E per metre; the bonds would soften "
                         f"the body to E_eff/E = {soft:.3g}): it looks like {trap}",
                         "give K in N/m^3, e.g. stiffness = { multiple_of_E = 100.0, per_length = 1.0e-3 } "
                         "(= 100 E/mm; gdem advise picks K for a target softening), or pass --force to run it anyway"))
    elif soft < MIN_SOFTENING:
        warnings.append(f"[bond] stiffness K = {K:.4g} N/m^3 = {per_mm:.3g} E/mm softens the body by "
                        f"{100 * (1 - soft):.3g} % along {axis} (E_eff/E = {soft:.4g} by the S formula, more than "
                        f"{100 * (1 - MIN_SOFTENING):g} %); if that is not intended, check the units: {trap} "
                        "(gdem advise picks K for a target softening)")
    return refusals, warnings


def check_plausible(scenario, system=None, dt: float | None = None, n_steps: int | None = None, force: bool = False,
                    warn=print_warning, limits: Limits | None = None) -> dict | None:
    """Refuse (InputError) a scenario beyond the limits, warn (``warn(message)``) about a suspect
    bond stiffness; returns the cost estimate (see :func:`estimate_cost`, plus ``"exact"``:
    whether the step count is the run's) or None when nothing could be estimated yet.

    ``system`` None: the scenario alone (mesh generator target, a user dt's step count);
    ``dt`` None with a system: the step from the Gershgorin bound (before the Lanczos);
    ``dt`` given: the run's step (``n_steps`` defaults to ceil(end / dt)). ``force``: every
    refusal becomes a warning. ``warn`` None: no warnings."""
    limits = limits or Limits.from_env()
    warn = warn or (lambda message: None)
    refusals: list[tuple] = []  # (problem, fix[, hard: not even with --force])
    force_fix = "or pass --force to go on anyway"
    end, spec = scenario.time.end, scenario.time
    # 1. the mesh a generator is asked for (before meshing)
    target = mesh_target(scenario.mesh) if system is None else None
    if target is not None and target[0] >= limits.max_tets:
        n, how = target
        refusals.append((f"[mesh] the {scenario.mesh.generator} generator is asked for about {n:.3g} tets ({how}), "
                         f"at or above the limit of {limits.max_tets:.3g} (the run would need about "
                         f"{_gb(estimate_cost({'n_tets': n, 'kind': scenario.model.kind}, 1, lanczos=True)['peak_memory_bytes'])} "
                         "of memory with the stable-step estimate, and meshing alone takes long)",
                         "use fewer tets (a coarser [mesh] n_tets or element_size), raise GDEM_MAX_TETS, "
                         + force_fix))
    # 2. the step count
    exact = False
    n_low = n_mid = None
    if n_steps is not None or dt is not None or spec.dt is not None:
        step = dt if dt is not None else spec.dt
        n_mid = n_low = float(n_steps) if n_steps is not None else (math.ceil(end / step * (1 - 1e-12)) if step > 0
                                                                    else math.inf)
        exact = True
        what = f"dt = {step:.4g} s"
    elif system is not None:
        dt_g = gershgorin_dt(system) * spec.safety_factor
        # the run's step is 1x to (at most about) 2x this bound: the count halved is a safe lower estimate
        n_mid = end / (1.2 * dt_g) if dt_g > 0 else math.inf
        n_low = end / (2.0 * dt_g) if dt_g > 0 else math.inf
        what = f"dt of about {1.2 * dt_g:.4g} s (Gershgorin bound of the stable step x {spec.safety_factor:g})"
    if n_low is not None and n_low > limits.max_steps:
        if exact and spec.dt is not None and dt is None:
            fix = "use a larger [time] dt (or let dt be automatic: dt = \"auto\")"
        else:
            fix = ("check the material and the mesh (small or flat tets shorten the step)" if system is None
                   or system.kind != "particles" else
                   f"check the bond stiffness (K = {_bond_k(system):.4g} N/m^3 = "
                   f"{_bond_k(system) * 1e-3 / system.material.young_modulus:.3g} E/mm; a stiffer bond means a "
                   "shorter step: gdem advise shows the step a stiffness costs), the material and the mesh")
        hard = n_low > HARD_MAX_STEPS
        refusals.append((f"[time] {_steps_text(n_low)} steps to t = {end:g} s with {what}, more than the limit of "
                         f"{limits.max_steps:.3g} steps" + (" (beyond 1e15 steps no run is possible, not even with "
                                                            "--force)" if hard else ""),
                         f"{fix}, shorten [time] end" + ("" if hard else f", raise GDEM_MAX_STEPS, {force_fix}"),
                         hard))
    # 3. memory and wall time
    cost = None
    if system is not None or target is not None:
        counts = system if system is not None else {"n_tets": target[0], "kind": scenario.model.kind}
        cost = estimate_cost(counts, n_mid if n_mid is not None else 0, lanczos=dt is None and n_steps is None)
        cost["exact"] = exact
        mem = limits.memory()
        if cost["peak_memory_bytes"] > mem:
            basis = (f"; the stable-step estimate holds {LANCZOS_VECTORS} vectors of 3 x {cost['n_nodes']} values"
                     if cost["peak_memory_bytes"] > cost["memory_bytes"] else "")
            refusals.append((f"the run needs about {_gb(cost['peak_memory_bytes'])} of memory "
                             f"({cost['n_tets']} tets, {cost['kind']}{basis}), more than the {_gb(mem)} available",
                             f"use a coarser mesh, a machine with more memory, raise GDEM_MAX_MEMORY_GB, {force_fix}"))
        if n_low is not None and math.isfinite(n_low):
            low_s = cost["seconds"] * (n_low / n_mid if n_mid else 1.0)
            if low_s > limits.max_wall_s:
                refusals.append((f"the run would take about {_duration(cost['seconds'])} on this machine "
                                 f"({_steps_text(n_mid)} steps x {cost['n_tets']} tets at {cost['ns_per_tet_step']:.3g} "
                                 f"ns per tet-step, measured), more than the limit of {_duration(limits.max_wall_s)}",
                                 "use a coarser mesh, a larger step or a shorter [time] end, raise "
                                 f"GDEM_MAX_WALL_HOURS, {force_fix}"))
    # 4. the bond stiffness
    stiff_refusals, stiff_warnings = _stiffness_findings(scenario, system) if (dt is None and n_steps is None) \
        else ([], [])
    refusals += stiff_refusals
    for message in stiff_warnings:
        warn(message)
    if refusals:
        hard = [r for r in refusals if len(r) > 2 and r[2]]
        if hard or not force:
            problem, fix = (hard or refusals)[0][:2]
            raise InputError(problem, fix)
        for problem, *_ in refusals:
            warn(f"{problem} (going on: --force)")
    return cost


def describe_cost(cost: dict) -> str:
    """One line for ``gdem check``: steps, wall time and memory on this machine."""
    steps = _steps_text(cost["n_steps"])
    return (f"estimated on this machine: {_duration(cost['seconds'])} for {steps} steps "
            f"({cost['ns_per_tet_step']:.3g} ns per tet-step on {cost['threads']} thread(s), {cost['path']}; "
            f"measured {cost['ns_per_tet_step_measured']:.3g} ns fused, 1 thread), "
            f"memory about {_gb(cost['memory_bytes'])}")


__all__ = ["Limits", "available_memory", "ns_per_tet_step", "measure_ns_per_tet_step", "estimate_cost",
           "check_plausible", "mesh_target", "gershgorin_dt", "bond_softening", "describe_cost", "step_path"]
