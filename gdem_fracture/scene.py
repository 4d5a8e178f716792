"""The engine's value types: a scene (mesh, material, model, bond, loads, time, output) and its parts.

All values are SI: m, kg, s, Pa, N. The loader (``gdem_fracture.scenario.loader``)
builds these from a TOML document and rejects anything else at load time.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, Union


# ----------------------------------------------------------------------------- selections
@dataclass(frozen=True)
class BoxSelector:
    """Everything whose points all lie in the axis-aligned box [lo, hi] (m)."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]


@dataclass(frozen=True)
class PlaneSelector:
    """Everything within ``tolerance`` (m) of the plane through ``point`` with ``normal``."""

    point: tuple[float, float, float]
    normal: tuple[float, float, float]
    tolerance: float


@dataclass(frozen=True)
class GroupSelector:
    """A named physical group of the mesh (gmsh physical name)."""

    name: str


Selector = Union[BoxSelector, PlaneSelector, GroupSelector]


# ----------------------------------------------------------------------------- time functions
@dataclass(frozen=True)
class ThesisPulse:
    """The thesis polynomial pulse: sigma(t) = P7(s t) s / (3.14 * 100 mm^2) in Pa, 0 after 1.755e-4/s."""

    scale: float = 1.0  # s: 10 = ten times shorter and higher, same impulse


@dataclass(frozen=True)
class HalfSine:
    """amplitude * sin(pi (t - start) / duration) on [start, start + duration], else 0."""

    amplitude: float
    duration: float
    start: float = 0.0


@dataclass(frozen=True)
class Table:
    """Piecewise-linear table (t, value) from a CSV file of two columns; 0 outside unless hold_last."""

    times: tuple[float, ...]
    values: tuple[float, ...]
    source: str = ""
    hold_last: bool = False


@dataclass(frozen=True)
class Constant:
    value: float = 1.0


@dataclass(frozen=True)
class SmoothRamp:
    """value * smoothstep((t - start)/duration): 0 before start, value after start + duration."""

    value: float
    duration: float
    start: float = 0.0


TimeFunctionSpec = Union[ThesisPulse, HalfSine, Table, Constant, SmoothRamp]


# ----------------------------------------------------------------------------- sections
@dataclass(frozen=True)
class MeshSpec:
    generator: Literal["rod", "file", "notched_beam", "dcb"]
    # rod builder (axis z, centred at the origin)
    length: float = 1.0
    diameter: float = 0.02
    n_tets: int | None = None  # target tet count (the builder searches the element size)
    element_size: float | None = None
    optimize: bool = True
    # external mesh
    file: Path | None = None
    scale: float = 1.0  # multiply file coordinates by this to get metres
    fix_orientation: bool = False
    # built-in builders (gdem_fracture.mesh.beams): keyword arguments
    builder_args: dict = field(default_factory=dict)
    # tet ordering in memory (performance only)
    sort_axis: Literal["auto", "x", "y", "z", "none"] = "auto"


@dataclass(frozen=True)
class MaterialSpec:
    density: float  # kg/m^3
    young_modulus: float  # Pa
    poisson_ratio: float


@dataclass(frozen=True)
class BodySpec:
    """``[[bodies]]``: tets with their own material (gdem_fracture.materials)."""

    name: str
    tets: "Selector"
    material: MaterialSpec


@dataclass(frozen=True)
class ModelSpec:
    kind: Literal["particles", "continuum", "adaptive"] = "particles"
    kinematics: Literal["corotational", "small_strain"] = "corotational"
    damping: float = 0.0  # mass-proportional damping alpha (1/s): f = -alpha m v
    quasi_static: bool = False  # a slow loading meant to be quasi-static: the kinetic ratio is checked
    kinetic_ratio_limit: float = 0.05  # largest kinetic / internal energy before the internal energy peaks
    # damping that does not fight a quasi-static load (gdem_fracture.damping)
    local_damping: float = 0.0  # Cundall's local damping c in [0, 1): f -= c |f| sign(v) per dof
    stiffness_damping: float = 0.0  # Rayleigh beta (s): f = -beta K v (shortens the stable step)
    kinetic_damping: bool = False  # zero the velocities when the kinetic energy passes a peak
    kinetic_damping_correction: bool = False  # ... and move back to the peak's position
    insertion_interval: int = 1  # adaptive: check the faces for insertion every n-th step


@dataclass(frozen=True)
class RandomField:
    """A per-bond random parameter: drawn once per bond from ``distribution`` with ``seed``.

    normal: mean, std (values outside the parameter's range are clipped to it);
    uniform: low, high; weibull: scale, shape (scale * Weibull(shape)).
    """

    distribution: Literal["normal", "uniform", "weibull"]
    a: float  # mean | low | scale
    b: float  # std | high | shape
    seed: int = 0


@dataclass(frozen=True)
class BondRegion:
    """Bonds with their own parameters: the interior faces ``faces`` selects (all 3 nodes
    selected), or with ``outside`` every face it does NOT select, get ``parameters`` (name ->
    value, same law) instead of the [bond] values. E.g. a crack path: the bulk (outside the
    ligament) 4 x stronger, so only the ligament can crack."""

    faces: Selector
    parameters: dict  # parameter name -> value (validated against the law declaration)
    outside: bool = False
    name: str = ""


@dataclass(frozen=True)
class BondSpec:
    law: str = "linear_elastic"
    parameters: dict = field(default_factory=dict)  # validated against the law declaration
    law_file: Path | None = None  # a user law: [bond] law = "file:path/to/law.py"
    unbonded: "Selector | None" = None  # interior faces that get no bond (a pre-crack)
    fields: dict = field(default_factory=dict)  # parameter name -> RandomField (per-bond values)
    regions: tuple = ()  # BondRegion, applied in order (a later region overrides an earlier one)
    insertion: "Selector | None" = None  # adaptive: the interior faces that may crack (default: all)
    bonded: "Selector | None" = None  # adaptive with an intrinsic law: the faces bonded from the start


@dataclass(frozen=True)
class FailureSpec:
    """Bond failure: a criterion (constitutive.failure) composed with the law; deleted bonds'
    faces then meet in compression-only contact."""

    criterion: str | None = None  # None: no failure stage
    parameters: dict = field(default_factory=dict)
    contact: bool = True
    contact_stiffness: float | None = None  # N/m^3, default the law's normal elastic stiffness


@dataclass(frozen=True)
class ContactSpec:
    """General contact among free surfaces (gdem_fracture.contact): node-to-face penalty contact of
    the mesh's boundary triangles (continuum) or of every tet face without a bond (particles).

    None values take the defaults from the mesh: penalty E / (4 h), skin 0.2 h (h the median tet edge)."""

    penalty: "float | dict | None" = None  # N/m^3 (or {"multiple_of_E": n, "per_length": h} from Python)
    friction: float = 0.0  # Coulomb mu (0: frictionless)
    skin: float | None = None  # m: broad-phase margin, and the deepest penetration looked for


@dataclass(frozen=True)
class TractionLoad:
    """Traction on a face set: direction (unit-free vector, or 'inward_normal') x time function (Pa)."""

    faces: Selector
    direction: tuple[float, float, float] | Literal["inward_normal"]
    time_function: TimeFunctionSpec
    name: str = ""


@dataclass(frozen=True)
class VelocityLoad:
    """Prescribed velocity on a node set: direction x time function (m/s) on the listed components."""

    nodes: Selector
    direction: tuple[float, float, float]
    time_function: TimeFunctionSpec
    components: tuple[int, ...] = (0, 1, 2)
    name: str = ""


Load = Union[TractionLoad, VelocityLoad]


# ----------------------------------------------------------------------------- initial conditions
# An initial velocity (m/s) of the nodes a selector picks (None: all nodes), evaluated at each
# node's reference position x (m) and applied once before the first step (never on a resume).
# Several entries add up (superposition); components a velocity load prescribes keep the
# load's value (gdem_fracture.initial).
@dataclass(frozen=True)
class InitialVelocity:
    """v = velocity (m/s), the same at every selected node."""

    velocity: tuple[float, float, float]
    nodes: "Selector | None" = None
    name: str = ""


@dataclass(frozen=True)
class InitialVelocityField:
    """v = velocity + gradient (x - center): a linear field; gradient (1/s) is a 3 x 3 matrix given
    by rows, e.g. eps_dot I (uniform expansion) or [[0, g, 0], [0, 0, 0], [0, 0, 0]] (simple shear)."""

    gradient: tuple  # ((B00, B01, B02), (B10, ...), (B20, ...)) in 1/s
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m/s at ``center``
    center: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m
    nodes: "Selector | None" = None
    name: str = ""


@dataclass(frozen=True)
class InitialRigidMotion:
    """v = velocity + angular_velocity x (x - center): a rigid motion (m/s, rad/s, m)."""

    angular_velocity: tuple[float, float, float]  # rad/s
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m/s of the point ``center``
    center: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m
    nodes: "Selector | None" = None
    name: str = ""


Initial = Union[InitialVelocity, InitialVelocityField, InitialRigidMotion]


@dataclass(frozen=True)
class TimeSpec:
    end: float  # s
    dt: float | None = None  # None = automatic (safety_factor x stable limit)
    safety_factor: float = 0.9
    output_interval: float = 1.0e-6
    mass_scaling_dt: float | None = None  # s: add nodal mass where needed so dt_stable reaches this


@dataclass(frozen=True)
class Gauge:
    """Mean displacement of node set ``nodes`` minus that of ``minus`` (if given), along
    ``direction`` (m): e.g. the crack mouth opening (CMOD), or a load-point deflection.

    ``points`` / ``minus_points``: coordinates (m) whose mesh node (the nearest, within
    ``tolerance`` m; default 1e-6 x the body's bounding-box diagonal) joins the node set, instead
    of or besides the selector: e.g. a CMOD gauge at x = -+10 mm."""

    name: str
    nodes: "Selector | None"
    direction: tuple[float, float, float]
    minus: "Selector | None" = None
    points: tuple = ()  # ((x, y, z), ...)
    minus_points: tuple = ()
    tolerance: float | None = None


@dataclass(frozen=True)
class OutputSpec:
    sections: tuple[float, ...] = ()  # z positions (m) of section-averaged output
    section_axis: int = 2
    field_interval: float = 0.0  # s between ParaView snapshots (0 = none)
    plots: bool = True
    progress: bool = True
    checkpoint_interval: float = 60.0  # wall-clock s between checkpoints (0 = none)
    gauges: tuple = ()  # Gauge


@dataclass(frozen=True)
class ReferenceSpec:
    kind: Literal["none", "semi_infinite_rod"] = "none"
    loaded_end: float | None = None  # axial coordinate (m) of the loaded end
    section: float = 0.0  # where errors are measured (m)


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    mesh: MeshSpec
    material: MaterialSpec
    model: ModelSpec
    bond: BondSpec
    loads: tuple[Load, ...]
    time: TimeSpec
    output: OutputSpec
    reference: ReferenceSpec
    failure: FailureSpec = field(default_factory=FailureSpec)
    initial: tuple = ()  # Initial (InitialVelocity, InitialVelocityField, InitialRigidMotion), summed
    contact: "ContactSpec | None" = None  # [contact]: general contact among free surfaces (None: off)
    bodies: tuple = ()  # BodySpec: tets with their own material ([[bodies]]; the rest has ``material``)
    source: Path | None = None
    document: dict = field(default_factory=dict)  # the validated TOML document, stored in results
    overrides: tuple = ()  # the ``section.key=value`` changes applied to the file (--set, or from Python)
