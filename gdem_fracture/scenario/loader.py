"""Load and validate scenario TOML files into :class:`gdem_fracture.scene.Scenario`.

Scenario files are data: they are read with :mod:`tomllib` and checked against
the schema below; nothing in them is ever evaluated. Every problem is an
:class:`~gdem_fracture.errors.InputError` that names the section and key and
says how to fix it. All values are SI (m, kg, s, Pa, N).

Sections (required: scenario, mesh, material, time)::

    [scenario]  name, description, units = "SI"
    [mesh]      generator = "rod" | "file", sort_axis
                rod:  length, diameter, n_tets | element_size, optimize
                file: file, scale, fix_orientation
    [material]  density, young_modulus, poisson_ratio
    [model]     kind = "particles" | "continuum", kinematics = "corotational" | "small_strain"
                damping, local_damping, stiffness_damping, kinetic_damping, kinetic_damping_correction,
                quasi_static, kinetic_ratio_limit
    [bond]      law = "linear_elastic", <law parameters>, unbonded, [[bond.regions]]
                (N/m^3 parameters may be { multiple_of_E = n, per_length = L } = n E / L)
                regions: name, faces (selector), outside, parameters = { <law parameters> }
    [[loads]]   kind = "traction" | "velocity", name, faces | nodes, direction,
                components (velocity), time_function
    [[initial]] kind = "constant" | "linear" | "rigid", name, nodes (default all), velocity (m/s),
                linear: gradient (3 x 3, 1/s), center (m); rigid: angular_velocity (rad/s), center (m)
                (entries add up; gdem_fracture.initial)
    [time]      end, dt = "auto" | number, safety_factor, output_interval
    [output]    sections, section_axis, field_interval, plots, progress
    [reference] kind = "none" | "semi_infinite_rod", loaded_end, section
"""
from __future__ import annotations

import copy
import dataclasses
import json
import math
import re
import tomllib
from difflib import get_close_matches
from pathlib import Path
from typing import Iterable

from gdem_fracture.errors import InputError, as_gdem_error
from gdem_fracture.scene import (
    BodySpec,
    BondRegion,
    BondSpec,
    ContactSpec,
    Gauge,
    FailureSpec,
    RandomField,
    BoxSelector,
    Constant,
    GroupSelector,
    HalfSine,
    MaterialSpec,
    MeshSpec,
    ModelSpec,
    OutputSpec,
    PlaneSelector,
    ReferenceSpec,
    Scenario,
    SmoothRamp,
    Table,
    ThesisPulse,
    TimeSpec,
    TractionLoad,
    VelocityLoad,
    InitialRigidMotion,
    InitialVelocity,
    InitialVelocityField,
)
from gdem_fracture.scenario.overrides import apply_overrides

UNITS_DOC = "docs/units.md"
_REQUIRED = object()

SECTIONS = ("scenario", "mesh", "material", "bodies", "model", "bond", "failure", "contact", "loads", "initial",
            "time", "output", "reference")
BODY_KEYS = ("name", "tets") + ("density", "young_modulus", "poisson_ratio")
CONTACT_KEYS = ("penalty", "friction", "skin")
FAILURE_KEYS = ("criterion", "contact", "contact_stiffness")
RANDOM_FIELD_KEYS = {"normal": ("mean", "std"), "uniform": ("low", "high"), "weibull": ("scale", "shape")}
REQUIRED_SECTIONS = ("scenario", "mesh", "material", "time")

SCENARIO_KEYS = ("name", "description", "units")
MESH_COMMON = ("generator", "sort_axis")
MESH_ROD = ("length", "diameter", "n_tets", "element_size", "optimize")
MESH_FILE = ("file", "scale", "fix_orientation")
# built-in geometry builders: generator name -> (module, function); their keyword arguments
# are the [mesh] keys (numbers in m, integers, booleans), read from the function signature
from gdem_fracture.mesh import MESH_BUILDERS  # noqa: E402  (generator name -> (module, function))


def _builder_keys(generator: str) -> dict:
    import importlib
    import inspect

    module, fn = MESH_BUILDERS[generator]
    sig = inspect.signature(getattr(importlib.import_module(module), fn))
    return {k: p.default for k, p in sig.parameters.items()}
MATERIAL_KEYS = ("density", "young_modulus", "poisson_ratio")
MODEL_KEYS = ("kind", "kinematics", "damping", "quasi_static", "kinetic_ratio_limit", "local_damping",
              "stiffness_damping", "kinetic_damping", "kinetic_damping_correction", "insertion_interval")
LOAD_COMMON = ("kind", "name", "direction", "time_function")
LOAD_TRACTION = ("faces",)
LOAD_VELOCITY = ("nodes", "components")
INITIAL_COMMON = ("kind", "name", "nodes")
INITIAL_KINDS = {"constant": ("velocity",), "linear": ("gradient", "velocity", "center"),
                 "rigid": ("angular_velocity", "velocity", "center")}
INITIAL_KEYS = INITIAL_COMMON + ("velocity", "gradient", "angular_velocity", "center")
TIME_KEYS = ("end", "dt", "safety_factor", "output_interval", "mass_scaling_dt")
OUTPUT_KEYS = ("sections", "section_axis", "field_interval", "plots", "progress", "checkpoint_interval", "gauges")
GAUGE_KEYS = ("name", "nodes", "minus", "direction", "point", "points", "minus_point", "minus_points", "tolerance")
REGION_KEYS = ("name", "faces", "outside", "parameters", "law")
REFERENCE_KEYS = ("kind", "loaded_end", "section")
SELECTOR_KINDS = ("box", "plane", "group")
MULTIPLE_OF_E_KEYS = ("multiple_of_E", "per_length")
TIME_FUNCTION_KEYS = {
    "thesis_pulse": ("scale",),
    "half_sine": ("amplitude", "duration", "start"),
    "table": ("file", "hold_last"),
    "constant": ("value",),
    "smooth_ramp": ("value", "duration", "start"),
}
AXES = {"x": 0, "y": 1, "z": 2}


# ----------------------------------------------------------------------------- helpers
def show(value, limit: int = 60) -> str:
    """A value as it would be written in TOML (short; for error messages)."""

    def rec(v, depth):
        if depth > 4:
            return "..."
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v, ensure_ascii=False)
        if isinstance(v, float):
            return repr(v) if math.isfinite(v) else ("nan" if v != v else ("inf" if v > 0 else "-inf"))
        if isinstance(v, int):
            return str(v) if abs(v) < 10**30 else ("<huge integer>" if v > 0 else "<huge negative integer>")
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(rec(x, depth + 1) for x in list(v)[:8]) + (", ..." if len(v) > 8 else "") + "]"
        if isinstance(v, dict):
            items = list(v.items())[:6]
            body = ", ".join(f"{key_text(k)} = {rec(x, depth + 1)}" for k, x in items)
            return "{ " + body + (", ..." if len(v) > 6 else "") + " }"
        return repr(v)

    text = rec(value, 0)
    return text if len(text) <= limit else text[: limit - 3] + "..."


_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def key_text(key) -> str:
    """A key as written in TOML: bare if possible, else quoted (never spans lines)."""
    if isinstance(key, str) and _BARE.fullmatch(key):
        return key
    return json.dumps(key, ensure_ascii=False) if isinstance(key, str) else repr(key)


#: TOML's names of the Python types a TOML document holds (bool before int: a bool is an int)
_TOML_TYPES = ((bool, "boolean"), (int, "integer"), (float, "float"), (str, "string"), (list, "array"),
               (dict, "table"))


def type_name(value) -> str:
    return next((name for kind, name in _TOML_TYPES if isinstance(value, kind)), type(value).__name__)


def _has_control(text: str) -> bool:
    """True if ``text`` has a control character (line break, tab, NUL, ...)."""
    return any(ord(c) < 32 or 127 <= ord(c) < 160 for c in text)


def _g(v: float) -> str:
    return f"{v:g}"


def unknown(problem: str, key: str, valid: Iterable[str], what: str = "keys") -> InputError:
    """InputError for an unknown name: the nearest valid one in the problem, the valid ones in the fix."""
    valid = list(valid)
    near = get_close_matches(key, valid, n=1, cutoff=0.6) if isinstance(key, str) else []
    listing = ", ".join(f"'{v}'" for v in valid)
    if near:
        return InputError(f"{problem}; did you mean '{near[0]}'?", f"use '{near[0]}' (valid {what}: {listing})")
    return InputError(problem, f"use one of the valid {what}: {listing}")


class Node:
    """A table of the document with its location, for typed access with good messages.

    ``section`` is the section label without brackets (``material``, ``loads.0``);
    ``prefix`` the dotted path of nested tables inside it (``faces.box.``).
    """

    def __init__(self, data, section: str, prefix: str = ""):
        self.section = section
        self.prefix = prefix
        where = f"[{section}]" + (f" {prefix[:-1]}" if prefix else "")
        if not isinstance(data, dict):
            if prefix:
                raise InputError(
                    f"{where} must be a table, got {show(data)} ({type_name(data)})",
                    f"write {prefix[:-1]} = {{ ... }} as an inline table",
                )
            raise InputError(
                f"[{section}] must be a table (section), got {show(data)} ({type_name(data)})",
                f"write it as a [{section}] section with key = value lines",
            )
        for k in data:
            if not isinstance(k, str):
                raise InputError(f"{where} has a key {k!r} that is not text", "keys must be names")
        self.data = data
        self.where = where

    # -- naming
    def name(self, key: str) -> str:
        return f"[{self.section}] {self.prefix}{key}"

    def child(self, key: str) -> "Node":
        return Node(self.data[key], self.section, f"{self.prefix}{key}.")

    def has(self, key: str) -> bool:
        return key in self.data

    def check_keys(self, valid: Iterable[str], what: str = "") -> None:
        valid = list(valid)
        for key in self.data:
            if key not in valid:
                inside = f"in {self.where}" + (f" ({what})" if what else "")
                raise unknown(f"unknown key '{key_text(key)}' {inside}", key, valid)

    def require(self, key: str, meaning: str, example: str) -> None:
        if key not in self.data:
            raise InputError(f"{self.name(key)} is missing ({meaning})", f"add {self.prefix}{key} = {example} to {self.where}")

    # -- typed values
    def _number_value(self, key: str, value, unit: str, example: str) -> float:
        return _finite_number(self.name(key), value, (" in " + unit) if unit else "",
                              f"write e.g. {self.prefix}{key} = {example}", f"give a finite value, e.g. {example}")

    def number(
        self,
        key: str,
        unit: str = "",
        default=_REQUIRED,
        *,
        gt: float | None = None,
        ge: float | None = None,
        le: float | None = None,
        lt: float | None = None,
        example: str = "1.0",
        meaning: str = "",
    ) -> float:
        if key not in self.data:
            if default is _REQUIRED:
                self.require(key, meaning or (f"a number in {unit}" if unit else "a number"), example)
            return default
        v = self._number_value(key, self.data[key], unit, example)
        u = f" {unit}" if unit else ""
        for bound, ok, op in ((gt, lambda: v > gt, ">"), (ge, lambda: v >= ge, ">="), (lt, lambda: v < lt, "<"), (le, lambda: v <= le, "<=")):
            if bound is not None and not ok():
                raise InputError(f"{self.name(key)} = {_g(v)}{u} is out of range: it must be {op} {_g(bound)}", f"give a value {op} {_g(bound)}{u}")
        return v

    def integer(self, key: str, default=_REQUIRED, *, gt: int | None = None, example: str = "1000") -> int | None:
        if key not in self.data:
            if default is _REQUIRED:
                self.require(key, "an integer", example)
            return default
        value = self.data[key]
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(
                f"{self.name(key)} must be an integer, got {show(value)} ({type_name(value)})",
                f"write e.g. {self.prefix}{key} = {example}",
            )
        if gt is not None and value <= gt:
            raise InputError(f"{self.name(key)} = {show(value)} is out of range: it must be > {gt}", f"give an integer > {gt}")
        return value

    def boolean(self, key: str, default=_REQUIRED) -> bool:
        if key not in self.data:
            if default is _REQUIRED:
                self.require(key, "true or false", "true")
            return default
        value = self.data[key]
        if not isinstance(value, bool):
            raise InputError(
                f"{self.name(key)} must be a boolean (true or false), got {show(value)} ({type_name(value)})",
                f"write {self.prefix}{key} = true or {self.prefix}{key} = false (no quotes)",
            )
        return value

    def string(self, key: str, default=_REQUIRED, *, choices: Iterable[str] | None = None, example: str = '"..."', nonempty: bool = False) -> str:
        choices = list(choices) if choices is not None else None
        if key not in self.data:
            if default is _REQUIRED:
                ex = f'"{choices[0]}"' if choices else example
                self.require(key, "one of " + ", ".join(f"'{c}'" for c in choices) if choices else "text", ex)
            return default
        value = self.data[key]
        if not isinstance(value, str):
            ex = f'"{choices[0]}"' if choices else example
            raise InputError(
                f"{self.name(key)} must be a string, got {show(value)} ({type_name(value)})",
                f"write e.g. {self.prefix}{key} = {ex}",
            )
        if choices is not None and value not in choices:
            raise unknown(
                f"{self.name(key)} = {show(value)} is not one of " + ", ".join(f"'{c}'" for c in choices),
                value, choices, "values",
            )
        if nonempty and not value.strip():
            raise InputError(f"{self.name(key)} is empty", f"give {self.prefix}{key} a name, e.g. {example}")
        return value

    def vector3(self, key: str, unit: str = "", default=_REQUIRED, *, example: str = "[0.0, 0.0, 1.0]", nonzero: bool = False) -> tuple[float, float, float]:
        if key not in self.data:
            if default is _REQUIRED:
                self.require(key, "3 numbers" + (f" in {unit}" if unit else ""), example)
            return default
        value = self.data[key]
        if not isinstance(value, list) or len(value) != 3:
            got = f"{len(value)} entries" if isinstance(value, list) else type_name(value)
            raise InputError(
                f"{self.name(key)} must be a list of 3 numbers{(' in ' + unit) if unit else ''}, got {show(value)} ({got})",
                f"write e.g. {self.prefix}{key} = {example}",
            )
        fix = f"write e.g. {self.prefix}{key} = {example}"
        out = [_finite_number(f"{self.name(key)}[{i}]", x, "", fix, fix) for i, x in enumerate(value)]
        if nonzero and not any(out):
            raise InputError(f"{self.name(key)} = {show(value)} is the zero vector", f"give a non-zero vector, e.g. {example}")
        return tuple(out)

    def existing_file(self, key: str, base_dir: Path, what: str, example: str) -> Path:
        value = self.string(key, example=example, nonempty=True)
        try:
            path = Path(value).expanduser()
            if not path.is_absolute():
                path = Path(base_dir) / path
            path = Path(path).resolve()
            ok = path.is_file()
        except (OSError, ValueError, RuntimeError):
            path, ok = Path(base_dir) / value.replace("\x00", ""), False
        if not ok:
            raise InputError(
                f"{self.name(key)} = {show(value)}: {what} {show(str(path), 200)} does not exist",
                "check the file name; relative paths are relative to the scenario file's folder",
            )
        return path


def _finite_number(name: str, value, unit_text: str, fix_type: str, fix_finite: str) -> float:
    """``value`` as a finite float, else the one-line error: not a number (``fix_type``), not finite
    (``fix_finite``); ``unit_text`` e.g. " in Pa"."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{name} must be a number{unit_text}, got {show(value)} ({type_name(value)})", fix_type)
    try:
        v = float(value)
    except OverflowError:
        v = math.inf
    if not math.isfinite(v):
        raise InputError(f"{name} = {show(value)} is not a finite number", fix_finite)
    return v


def _forbid_other(node: Node, keys: Iterable[str], selector_key: str, selector_value: str, owner: dict) -> None:
    """Keys that belong to another variant (e.g. 'file' with generator = 'rod')."""
    for key in node.data:
        if key in keys:
            for variant, vkeys in owner.items():
                if key in vkeys and variant != selector_value:
                    raise InputError(
                        f"{node.name(key)}: key '{key}' is only used with {selector_key} = '{variant}', "
                        f"not {selector_key} = '{selector_value}'",
                        f"remove {key} or set {selector_key} = '{variant}'",
                    )


# ----------------------------------------------------------------------------- sections
def _parse_scenario_section(doc: dict) -> tuple[str, str]:
    n = Node(doc["scenario"], "scenario")
    n.check_keys(SCENARIO_KEYS)
    name = n.string("name", example='"thesis_rod"', nonempty=True)
    # the name is the default output folder results/<name>: one plain folder name, no path
    if any(c in name for c in "/\\") or name.strip() in (".", "..") or _has_control(name):
        raise InputError(
            f"[scenario] name = {show(name)} cannot be a folder name (the default output folder is "
            f"results/<name>): it contains a path separator, a control character or is '.'/'..'",
            'use letters, digits, spaces, "_", "-" and ".", e.g. name = "thesis_rod"; choose the output folder with --out DIR',
        )
    description = n.string("description", "")
    units = n.string("units", "SI")
    if units != "SI":
        raise InputError(
            f"[scenario] units = {show(units)} is not supported: all values are SI (m, kg, s, Pa, N); "
            f"mm-based inputs like the thesis's (mm, t/mm^3, MPa, N/mm^3) must be converted (see {UNITS_DOC})",
            'convert the values to SI and set units = "SI" (or remove the key)',
        )
    return name, description


def _parse_mesh(doc: dict, base_dir: Path) -> MeshSpec:
    n = Node(doc["mesh"], "mesh")
    generator = n.string("generator", choices=("rod", "file") + tuple(MESH_BUILDERS))
    if generator in MESH_BUILDERS:
        defaults = _builder_keys(generator)
        n.check_keys(MESH_COMMON + tuple(defaults), f"generator '{generator}'")
        args = {}
        for key, default in defaults.items():
            if not n.has(key):
                continue
            if isinstance(default, bool):
                args[key] = n.boolean(key)
            elif key.startswith(("layers", "seed")):
                args[key] = n.integer(key, gt=0 if key.startswith("layers") else -1, example="4")
            elif key == "jitter":  # a fraction of the local edge length, not a length
                args[key] = n.number(key, "", ge=0.0, lt=0.5, example="0.25",
                                     meaning="a fraction of the local edge length, 0 <= jitter < 0.5")
            else:
                args[key] = n.number(key, "m", gt=0.0, example="0.01")
        return MeshSpec(generator=generator, builder_args=args,
                        sort_axis=n.string("sort_axis", "auto", choices=("auto", "x", "y", "z", "none")))
    n.check_keys(MESH_COMMON + MESH_ROD + MESH_FILE)
    variants = {"rod": MESH_ROD, "file": MESH_FILE}
    _forbid_other(n, MESH_ROD + MESH_FILE, "generator", generator, variants)
    sort_axis = n.string("sort_axis", "auto", choices=("auto", "x", "y", "z", "none"))
    if generator == "rod":
        length = n.number("length", "m", 1.0, gt=0.0, example="1.0")
        diameter = n.number("diameter", "m", 0.02, gt=0.0, example="0.02")
        if n.has("n_tets") and n.has("element_size"):
            raise InputError(
                "[mesh] n_tets and element_size are both given; the rod needs exactly one",
                "remove one of [mesh] n_tets or [mesh] element_size",
            )
        if not (n.has("n_tets") or n.has("element_size")):
            raise InputError(
                "[mesh] n_tets or element_size is missing: the rod generator needs one of them",
                "add n_tets = 1931 (target tet count) or element_size = 0.005 (m) to [mesh]",
            )
        n_tets = n.integer("n_tets", None, gt=0, example="1931")
        element_size = n.number("element_size", "m", None, gt=0.0, example="0.005")
        if element_size is not None and element_size > max(length, diameter):
            raise InputError(
                f"[mesh] element_size = {_g(element_size)} m is larger than the rod itself "
                f"(length {_g(length)} m, diameter {_g(diameter)} m)",
                "give the element size in m, smaller than the rod",
            )
        optimize = n.boolean("optimize", True)
        return MeshSpec(
            generator="rod", length=length, diameter=diameter, n_tets=n_tets, element_size=element_size,
            optimize=optimize, sort_axis=sort_axis,
        )
    if not n.has("file"):
        n.require("file", "the mesh file, relative to the scenario file's folder", '"rod.msh"')
    path = n.existing_file("file", base_dir, "mesh file", '"rod.msh"')
    scale = n.number("scale", "", 1.0, gt=0.0, example="1.0e-3", meaning="factor from file units to m")
    fix_orientation = n.boolean("fix_orientation", False)
    return MeshSpec(generator="file", file=path, scale=scale, fix_orientation=fix_orientation, sort_axis=sort_axis)


def _parse_material(doc: dict) -> MaterialSpec:
    n = Node(doc["material"], "material")
    n.check_keys(MATERIAL_KEYS)
    density = n.number("density", "kg/m^3", gt=0.0, example="2789.0", meaning="mass density in kg/m^3")
    # the unit-trap checks below are alike in shape only (duplicates lists them): each names the units
    # a value of that size comes from and its own conversion, which a table would hide
    if density < 1.0:
        raise InputError(
            f"[material] density = {_g(density)} kg/m^3 is implausibly small for a solid: it looks like "
            f"t/mm^3 (or g/mm^3) units; all values must be SI (see {UNITS_DOC})",
            f"give the density in kg/m^3 (1 t/mm^3 = 1e12 kg/m^3, so {_g(density)} t/mm^3 = {_g(density * 1e12)} kg/m^3)",
        )
    if density > 1.0e5:
        raise InputError(
            f"[material] density = {_g(density)} kg/m^3 is implausibly large (the densest metals are ~2.3e4 kg/m^3): "
            f"it looks like a value in other units (g/m^3?); all values must be SI (see {UNITS_DOC})",
            "give the density in kg/m^3, e.g. density = 2789.0",
        )
    young = n.number("young_modulus", "Pa", gt=0.0, example="72.8e9", meaning="Young's modulus in Pa")
    if young < 1.0e5:
        raise InputError(
            f"[material] young_modulus = {_g(young)} Pa is implausibly small for a solid: it looks like a value "
            f"in MPa (or N/mm^2); all values must be SI (see {UNITS_DOC})",
            f"give Young's modulus in Pa ({_g(young)} MPa = {_g(young * 1e6)} Pa)",
        )
    if young > 1.0e13:
        raise InputError(
            f"[material] young_modulus = {_g(young)} Pa is implausibly large (diamond, the stiffest solid, "
            f"has ~1.2e12 Pa): it looks like a value in other units; all values must be SI (see {UNITS_DOC})",
            "give Young's modulus in Pa, e.g. young_modulus = 72.8e9",
        )
    nu = n.number("poisson_ratio", "", example="0.33", meaning="Poisson's ratio, -1 < nu < 0.5")
    if nu == 0.5:
        raise InputError(
            "[material] poisson_ratio = 0.5 is out of range (-1, 0.5): nu = 0.5 is incompressible "
            "and cannot run with an explicit solver (infinite wave speed)",
            "give a value below 0.5, e.g. 0.33 for aluminium or 0.49 for a rubber-like solid",
        )
    if not (-1.0 < nu < 0.5):
        raise InputError(f"[material] poisson_ratio = {_g(nu)} is out of range (-1, 0.5)", "give a value in (-1, 0.5), e.g. 0.33")
    return MaterialSpec(density=density, young_modulus=young, poisson_ratio=nu)


def _parse_model(doc: dict) -> ModelSpec:
    if "model" not in doc:
        return ModelSpec()
    n = Node(doc["model"], "model")
    n.check_keys(MODEL_KEYS)
    kind = n.string("kind", "particles", choices=("particles", "continuum", "adaptive"))
    kinematics = n.string("kinematics", "corotational", choices=("corotational", "small_strain"))
    damping = n.number("damping", "1/s", 0.0, ge=0.0, example="100.0",
                       meaning="mass-proportional damping alpha: f = -alpha m v")
    quasi_static = n.boolean("quasi_static", False)
    limit = n.number("kinetic_ratio_limit", "", 0.05, gt=0.0, example="0.05",
                     meaning="largest kinetic / internal energy a quasi-static run may reach before its peak")
    # damping for quasi-static runs (gdem_fracture.damping)
    local = n.number("local_damping", "", 0.0, ge=0.0, lt=1.0, example="0.7",
                     meaning="Cundall's local damping c in [0, 1): f -= c |f| sign(v)")
    beta = n.number("stiffness_damping", "s", 0.0, ge=0.0, example="1.0e-7",
                    meaning="stiffness-proportional (Rayleigh beta) damping: f = -beta K v")
    kinetic = n.boolean("kinetic_damping", False)
    correction = n.boolean("kinetic_damping_correction", False)
    if correction and not kinetic:
        raise InputError("[model] kinetic_damping_correction = true needs kinetic_damping = true",
                         "set [model] kinetic_damping = true too, or remove kinetic_damping_correction")
    interval = n.integer("insertion_interval", 1, gt=0, example="1")
    if n.has("insertion_interval") and kind != "adaptive":
        raise InputError("[model] insertion_interval applies to kind = \"adaptive\" only",
                         'remove it, or set [model] kind = "adaptive"')
    return ModelSpec(kind=kind, kinematics=kinematics, damping=damping, quasi_static=quasi_static,
                     kinetic_ratio_limit=limit, local_damping=local, stiffness_damping=beta,
                     kinetic_damping=kinetic, kinetic_damping_correction=correction, insertion_interval=interval)


def _bond_value(n: Node, key: str, unit: str, young: float):
    value = n.data[key]
    if isinstance(value, dict):
        if unit != "N/m^3":
            raise InputError(
                f"{n.name(key)} is a table, but only N/m^3 stiffness parameters accept "
                f"{{ multiple_of_E = ..., per_length = ... }} (this one is in {unit or 'no unit'})",
                f"write {key} = <number in {unit}>" if unit else f"write {key} = <number>",
            )
        t = n.child(key)
        t.check_keys(MULTIPLE_OF_E_KEYS, "stiffness as a multiple of E")
        multiple = t.number("multiple_of_E", "", example="100", meaning="the stiffness as n x E / per_length")
        per_length = t.number("per_length", "m", gt=0.0, example="1.0e-3", meaning="the length (m) that n x E is divided by")
        k = multiple * young / per_length
        if not math.isfinite(k):
            raise InputError(f"{n.name(key)} = {multiple:g} x E / {per_length:g} m is not finite", "give smaller values")
        return k
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        extra = " or a table { multiple_of_E = 100, per_length = 1.0e-3 }" if unit == "N/m^3" else ""
        raise InputError(
            f"{n.name(key)} must be a number in {unit}{extra}, got {show(value)} ({type_name(value)})",
            f"write e.g. {key} = 7.28e15" if unit == "N/m^3" else f"write e.g. {key} = 1.0",
        )
    return n._number_value(key, value, unit, "1.0")


def _random_field(n: Node, key: str, param, law_name: str) -> RandomField:
    """A per-bond random parameter: { distribution = "normal", mean = .., std = .., seed = .. }."""
    from constitutive.errors import LawError

    t = n.child(key)
    dist = t.string("distribution", choices=tuple(RANDOM_FIELD_KEYS), example='"normal"')
    a_key, b_key = RANDOM_FIELD_KEYS[dist]
    t.check_keys(("distribution", a_key, b_key, "seed"), f"{dist} random field")
    a = t.number(a_key, param.unit, example="3.0e6")
    b = t.number(b_key, param.unit if dist != "weibull" else "", gt=0.0 if dist != "uniform" else None, example="0.3e6")
    seed = t.integer("seed", 0, example="1")
    if dist == "uniform":
        if not b > a:
            raise InputError(f"{t.name('high')} = {_g(b)} must be above low = {_g(a)}", "give low < high")
        try:
            param.validate(a, law_name)
            param.validate(b, law_name)
        except LawError as e:
            raise as_gdem_error(e) from None
    elif dist == "normal":
        try:
            param.validate(a, law_name)
        except LawError as e:
            raise as_gdem_error(e) from None
    else:
        if not a > 0.0:
            raise InputError(f"{t.name('scale')} must be > 0", "give a positive Weibull scale")
    return RandomField(distribution=dist, a=a, b=b, seed=seed)


def _parse_bond(doc: dict, model: ModelSpec, material: MaterialSpec, base_dir: Path | None = None) -> BondSpec:
    from constitutive import LawError, get_law, load_user_law

    if model.kind == "continuum" and "bond" not in doc:
        return BondSpec()
    # a [bond] section in continuum mode is still validated (typos fail at once) but unused,
    # so `--set model.kind=continuum` runs the FEM limit of any particle scenario
    if "bond" not in doc and model.kind == "adaptive":
        raise InputError("[bond] section is missing: adaptive mode needs an extrinsic law and its strength",
                         'add [bond] with law = "camacho_ortiz", sigma_c, G_c, penalty (docs/laws.md)')
    if "bond" not in doc:
        law = get_law(BondSpec().law)
        needed = [p for p in law.parameters if p.default is None]
        if needed:
            p = needed[0]
            raise InputError(
                f"[bond] section is missing: particle mode needs the bond {p.name} ({p.meaning}, {p.unit})",
                f"add a [bond] section with {p.name} = <value>, e.g. {p.name} = {{ multiple_of_E = 100, per_length = 1.0e-3 }}"
                if p.unit == "N/m^3" else f"add a [bond] section with {p.name} = <value>",
            )
        try:
            return BondSpec(law=law.name, parameters=law.parameter_values({}))
        except LawError as e:
            raise as_gdem_error(e) from None
    n = Node(doc["bond"], "bond")
    law_name = n.string("law", "linear_elastic", example='"linear_elastic"')
    law_file = None
    try:
        if law_name.startswith("file:"):
            law_file = (Path(base_dir or ".") / law_name[5:]).resolve()
            try:
                law = load_user_law(law_name[5:], base_dir)
            except (InputError, LawError) as e:
                raise InputError(f"[bond] law: {e.problem}", e.fix) from None
        else:
            law = get_law(law_name)
    except (InputError, LawError) as e:
        if law_file is not None:
            raise
        from constitutive import REGISTRY

        known = ", ".join(f"'{k}'" for k in sorted(REGISTRY))
        problem = e.problem if not _has_control(law_name) else f"unknown bond law {show(law_name)}"  # one line
        if e.fix.startswith("did you mean"):
            raise InputError(f"[bond] law: {problem}; {e.fix}", f"use a known law: {known}") from None
        raise InputError(f"[bond] law: {problem}", f"use a known law: {known}") from None
    units = {p.name: p.unit for p in law.parameters}
    declared = {p.name: p for p in law.parameters}
    given, fields = {}, {}
    if law.extrinsic and model.kind != "adaptive":
        raise InputError(f"[bond] law '{law.name}' is extrinsic (put on a face when it reaches its strength): "
                         f"it needs [model] kind = \"adaptive\", not \"{model.kind}\"",
                         'set [model] kind = "adaptive", or use a law with an elastic branch (e.g. "linear_softening")')
    # an intrinsic law with no damage never fails: in adaptive mode no face becomes a bond (the rod
    # with --set model.kind=adaptive is the continuum); a softening one must say where it sits
    if model.kind == "adaptive" and not law.extrinsic and not n.has("bonded") and law.damage_state:
        raise InputError(f"[model] kind = \"adaptive\" inserts cohesive faces with an extrinsic law; '{law.name}' is "
                         "intrinsic (it has an elastic branch): it goes on pre-designated faces only, [bond] bonded",
                         'use law = "camacho_ortiz" or "exponential_extrinsic" (docs/laws.md), or give '
                         'bonded = { group = "ligament" } (the faces that carry the law from the start)')
    unbonded = _parse_selector(n.child("unbonded"), "unbonded") if n.has("unbonded") else None
    insertion = bonded = None
    if n.has("insertion"):
        if model.kind != "adaptive":
            raise InputError("[bond] insertion (the faces that may crack) applies to [model] kind = \"adaptive\" only",
                             'remove it, or set [model] kind = "adaptive"')
        if not law.extrinsic:
            raise InputError(f"[bond] insertion: law '{law.name}' is intrinsic, it is not inserted (it is on the "
                             "[bond] bonded faces from the start)", "remove insertion, or use an extrinsic law")
        insertion = _parse_selector(n.child("insertion"), "insertion")
    if n.has("bonded"):
        if model.kind != "adaptive" or law.extrinsic:
            raise InputError("[bond] bonded (pre-designated faces of an intrinsic law) applies to [model] kind = "
                             "\"adaptive\" with an intrinsic law only",
                             "remove bonded (particle mode bonds every face: use unbonded or [[bond.regions]]; an "
                             "extrinsic law is inserted where [bond] insertion allows)")
        bonded = _parse_selector(n.child("bonded"), "bonded")
    own_keys = ("law", "unbonded", "regions", "insertion", "bonded")
    for key in n.data:
        if key in own_keys:
            continue
        if key not in units:
            raise unknown(f"unknown key '{key_text(key)}' in [bond] (bond law '{law.name}' has no parameter '{key_text(key)}')", key, [*own_keys, *units])
        value = n.data[key]
        if isinstance(value, dict) and "distribution" in value:
            fields[key] = _random_field(n, key, declared[key], law.name)
            given[key] = fields[key].a if fields[key].distribution != "uniform" else 0.5 * (fields[key].a + fields[key].b)
        else:
            given[key] = _bond_value(n, key, units[key], material.young_modulus)
    try:
        values = law.parameter_values(given)
    except (InputError, LawError) as e:  # a user law's check may still raise the engine's InputError
        raise InputError(f"[bond] {e.problem}", e.fix) from None
    regions = _parse_regions(n, law, law_name, given, material.young_modulus) if n.has("regions") else ()
    return BondSpec(law=law_name if law_file else law.name, parameters=values, law_file=law_file, fields=fields,
                    unbonded=unbonded, regions=regions, insertion=insertion, bonded=bonded)


def _parse_regions(n: Node, law, law_name: str, given: dict, young: float) -> tuple:
    """[[bond.regions]]: name, faces (selector), outside, parameters = { law parameter = value }."""
    from constitutive import LawError

    raw = n.data["regions"]
    if not isinstance(raw, list) or not all(isinstance(r, dict) for r in raw):
        raise InputError(f"[bond] regions must be an array of tables [[bond.regions]], got {show(raw)} ({type_name(raw)})",
                         'write [[bond.regions]] with faces = { group = "ligament" } and parameters = { ... }')
    units = {p.name: p.unit for p in law.parameters}
    regions = []
    for i, r in enumerate(raw):
        rn = Node(r, "bond", f"regions.{i}.")
        rn.check_keys(REGION_KEYS, "bond region")
        if rn.has("law") and rn.data["law"] != law_name:
            raise InputError(f"{rn.name('law')} = {show(rn.data['law'])}: a region keeps the [bond] law "
                             f"('{law_name}'), it changes its parameters only",
                             f"remove law from [[bond.regions]] {i} and give its parameters = {{ ... }} of '{law.name}'")
        name = rn.string("name", "", example='"bulk"')
        if not rn.has("faces"):
            rn.require("faces", "the interior faces whose bonds get the region's parameters", '{ group = "ligament" }')
        faces = _parse_selector(rn.child("faces"), "faces selector")
        outside = rn.boolean("outside", False)
        if not rn.has("parameters"):
            rn.require("parameters", f"the parameters of '{law.name}' on the region's bonds", "{ sigma_c = 13.2e6 }")
        pn = rn.child("parameters")
        if not pn.data:
            raise InputError(f"{rn.name('parameters')} is empty",
                             f"give at least one parameter of '{law.name}', e.g. parameters = {{ {law.parameters[0].name} = ... }}")
        own = {}
        for key, value in pn.data.items():
            if key not in units:
                raise unknown(f"unknown key '{key_text(key)}' in {rn.name('parameters')} (bond law '{law.name}' has no "
                              f"parameter '{key_text(key)}')", key, list(units), "parameters")
            if isinstance(value, dict) and "distribution" in value:
                raise InputError(f"{pn.name(key)} is a random field; a region's parameters are numbers",
                                 f"give {key} = <number>, or put the random field in [bond] itself")
            own[key] = _bond_value(pn, key, units[key], young)
        try:
            merged = law.parameter_values({**given, **own})
        except (InputError, LawError) as e:
            raise InputError(f"[bond] regions.{i} parameters: {e.problem}", e.fix) from None
        regions.append(BondRegion(faces=faces, parameters={k: merged[k] for k in own}, outside=outside, name=name))
    return tuple(regions)


def _parse_failure(doc: dict, model: ModelSpec, bond: BondSpec, base_dir: Path | None = None) -> FailureSpec:
    """[failure] criterion (+ its parameters), contact, contact_stiffness. Without the section, a
    damage law fails where its damage reaches 1 and a law without damage never fails."""
    from constitutive import LawError, get_law, load_user_law
    from constitutive.failure import default_criterion, get_criterion

    if model.kind == "continuum":
        return FailureSpec()
    if model.kind == "adaptive":
        if "failure" in doc:
            raise InputError("[failure] does not apply to [model] kind = \"adaptive\": an inserted face separates by "
                             "its own law (damage 1: contact only)", "remove the [failure] section")
        return FailureSpec()
    try:
        law = load_user_law(str(bond.law_file)) if bond.law_file else get_law(bond.law)
    except LawError as e:
        raise as_gdem_error(e) from None
    if "failure" not in doc:
        crit = default_criterion(law)
        return FailureSpec(criterion=crit.name if crit else None)
    n = Node(doc["failure"], "failure")
    name = n.string("criterion", example='"damage_reaches_one"')
    if name == "none":
        n.check_keys(("criterion",))
        return FailureSpec()
    try:
        crit = get_criterion(name)
    except LawError as e:
        raise InputError(f"[failure] criterion: {e.problem}", e.fix) from None
    n.check_keys(FAILURE_KEYS + tuple(p.name for p in crit.parameters), f"criterion '{crit.name}'")
    try:
        crit.check_law(law)
        values = crit.parameter_values({k: v for k, v in n.data.items() if k not in FAILURE_KEYS})
    except LawError as e:
        raise InputError(f"[failure] {e.problem}", e.fix) from None
    contact = n.boolean("contact", True)
    k_c = n.number("contact_stiffness", "N/m^3", None, gt=0.0, example="7.28e15") \
        if "contact_stiffness" in n.data else None
    return FailureSpec(criterion=crit.name, parameters=values, contact=contact, contact_stiffness=k_c)


def _parse_contact(doc: dict, model: ModelSpec, material: MaterialSpec) -> ContactSpec | None:
    """[contact] penalty (N/m^3 or { multiple_of_E, per_length }), friction (Coulomb mu >= 0), skin (m):
    general contact among free surfaces (gdem_fracture.contact); None without the section."""
    if "contact" not in doc:
        return None
    n = Node(doc["contact"], "contact")
    n.check_keys(CONTACT_KEYS)
    penalty = None
    if n.has("penalty"):
        penalty = _bond_value(n, "penalty", "N/m^3", material.young_modulus)
        if not penalty > 0.0:
            raise InputError(f"[contact] penalty = {_g(penalty)} N/m^3 is out of range: it must be > 0",
                             "give a penalty > 0 N/m^3, e.g. penalty = { multiple_of_E = 10.0, per_length = 1.0e-3 }, "
                             "or leave it out for E / (4 h)")
    friction = n.number("friction", "", 0.0, ge=0.0, example="0.3", meaning="the Coulomb friction coefficient")
    skin = n.number("skin", "m", None, gt=0.0, example="1.0e-4") if n.has("skin") else None
    return ContactSpec(penalty=penalty, friction=friction, skin=skin)


def _parse_time_function(n: Node, base_dir: Path):
    kinds = list(TIME_FUNCTION_KEYS)
    kind = n.string("kind", choices=kinds)
    n.check_keys(("kind",) + TIME_FUNCTION_KEYS[kind], f"time function '{kind}'")
    if kind == "thesis_pulse":
        return ThesisPulse(scale=n.number("scale", "", 1.0, gt=0.0, example="1.0"))
    if kind == "half_sine":
        return HalfSine(
            amplitude=n.number("amplitude", "", example="1.0e6", meaning="peak value (Pa for tractions, m/s for velocities)"),
            duration=n.number("duration", "s", gt=0.0, example="1.0e-5"),
            start=n.number("start", "s", 0.0, ge=0.0, example="0.0"),
        )
    if kind == "constant":
        return Constant(value=n.number("value", "", 1.0, example="1.0"))
    if kind == "smooth_ramp":
        return SmoothRamp(
            value=n.number("value", "", example="1.0e6", meaning="final value (Pa for tractions, m/s for velocities)"),
            duration=n.number("duration", "s", gt=0.0, example="1.0e-5"),
            start=n.number("start", "s", 0.0, ge=0.0, example="0.0"),
        )
    # table
    if not n.has("file"):
        n.require("file", "a CSV file of two columns t (s), value, relative to the scenario file's folder", '"pulse.csv"')
    path = n.existing_file("file", base_dir, "time function table", '"pulse.csv"')
    hold_last = n.boolean("hold_last", False)
    from gdem_fracture.loads.time_functions import load_table_csv

    try:
        table = load_table_csv(path)
    except InputError as e:
        raise InputError(f"{n.name('file')}: {e.problem}", e.fix) from None
    except (OSError, ValueError, UnicodeDecodeError) as e:
        raise InputError(f"{n.name('file')}: cannot read '{path}': {e}", "give a CSV file with two columns: t (s), value") from None
    return dataclasses.replace(table, hold_last=hold_last, source=table.source or str(path))


def _parse_selector(n: Node, base_what: str) -> object:
    n.check_keys(SELECTOR_KINDS, base_what)
    given = [k for k in SELECTOR_KINDS if n.has(k)]
    key = n.prefix[:-1]
    if not given:
        raise InputError(
            f"[{n.section}] {key} selects nothing: it needs one of 'box', 'plane', 'group'",
            f"write e.g. {key} = {{ box = {{ min = [-1, -1, 0.5], max = [1, 1, 0.5] }} }}",
        )
    if len(given) > 1:
        raise InputError(
            f"[{n.section}] {key} has both '{given[0]}' and '{given[1]}'; a selector takes exactly one of box, plane, group",
            f"keep one of {', '.join(given)} in {key}",
        )
    kind = given[0]
    if kind == "group":
        name = n.string("group", example='"loaded_end"', nonempty=True)
        if _has_control(name):
            raise InputError(
                f"{n.name('group')} = {show(name)} contains a control character (a line break?); "
                "a physical group name is one line of text",
                "write the group name as it is in the mesh file, e.g. group = \"loaded_end\"",
            )
        return GroupSelector(name=name)
    c = n.child(kind)
    if kind == "box":
        c.check_keys(("min", "max"), "box selector")
        lo = c.vector3("min", "m", example="[-1.0, -1.0, 0.5]")
        hi = c.vector3("max", "m", example="[1.0, 1.0, 0.5]")
        for i, axis in enumerate("xyz"):
            if lo[i] > hi[i]:
                raise InputError(
                    f"{c.name('min')} is above max in {axis}: {_g(lo[i])} > {_g(hi[i])} m",
                    "swap the values so that min <= max in every coordinate",
                )
        return BoxSelector(lo=lo, hi=hi)
    c.check_keys(("point", "normal", "tolerance"), "plane selector")
    point = c.vector3("point", "m", example="[0.0, 0.0, 0.5]")
    normal = c.vector3("normal", "", example="[0.0, 0.0, 1.0]", nonzero=True)
    norm = math.sqrt(sum(x * x for x in normal))
    tol = c.number("tolerance", "m", 1.0e-6, ge=0.0, example="1.0e-6")
    return PlaneSelector(point=point, normal=tuple(x / norm for x in normal), tolerance=tol)


def _parse_load(raw, index: int, base_dir: Path):
    section = f"loads.{index}"
    n = Node(raw, section)
    n.check_keys(LOAD_COMMON + LOAD_TRACTION + LOAD_VELOCITY)
    kind = n.string("kind", choices=("traction", "velocity"))
    _forbid_other(n, LOAD_TRACTION + LOAD_VELOCITY, "kind", kind, {"traction": LOAD_TRACTION, "velocity": LOAD_VELOCITY})
    name = n.string("name", "")
    target = "faces" if kind == "traction" else "nodes"
    if not n.has(target):
        n.require(target, f"which {target} the load acts on", "{ box = { min = [-1, -1, 0.5], max = [1, 1, 0.5] } }")
    selector = _parse_selector(n.child(target), f"{target} selector")
    if kind == "traction":
        if isinstance(n.data.get("direction"), str):
            direction = n.string("direction", choices=("inward_normal",))
        else:
            direction = n.vector3("direction", "", example='[0.0, 0.0, -1.0] or "inward_normal"', nonzero=True)
    else:
        direction = n.vector3("direction", "", example="[0.0, 0.0, 1.0]")
    if not n.has("time_function"):
        n.require("time_function", "how the load varies in time", '{ kind = "thesis_pulse" }')
    time_function = _parse_time_function(n.child("time_function"), base_dir)
    if kind == "traction":
        return TractionLoad(faces=selector, direction=direction, time_function=time_function, name=name)
    components = (0, 1, 2)
    if n.has("components"):
        value = n.data["components"]
        if not isinstance(value, list) or not value:
            raise InputError(
                f"{n.name('components')} must be a non-empty list of \"x\", \"y\", \"z\", got {show(value)} ({type_name(value)})",
                'write e.g. components = ["z"]',
            )
        comps = []
        for c in value:
            if not isinstance(c, str) or c not in AXES:
                raise InputError(f"{n.name('components')} has {show(c)}; components are \"x\", \"y\", \"z\"", 'write e.g. components = ["x", "z"]')
            if AXES[c] in comps:
                raise InputError(f"{n.name('components')} lists \"{c}\" twice", "list each component once")
            comps.append(AXES[c])
        components = tuple(comps)
    return VelocityLoad(nodes=selector, direction=direction, time_function=time_function, components=components, name=name)


def _parse_loads(doc: dict, base_dir: Path) -> tuple:
    if "loads" not in doc:
        return ()
    raw = doc["loads"]
    if not isinstance(raw, list):
        raise InputError(
            f"loads must be an array of tables, got {show(raw)} ({type_name(raw)})",
            "write each load as a [[loads]] section (double brackets)",
        )
    loads = [_parse_load(item, i, base_dir) for i, item in enumerate(raw)]
    seen = {}
    for i, load in enumerate(loads):
        if load.name:
            if load.name in seen:
                raise InputError(f"[loads.{i}] name = {show(load.name)} is already used by [loads.{seen[load.name]}]", "give every load its own name")
            seen[load.name] = i
    return tuple(loads)


def _matrix3(n: Node, key: str, unit: str, example: str) -> tuple:
    """A 3 x 3 matrix of finite numbers given by rows (``[[a, b, c], [d, e, f], [g, h, i]]``)."""
    if not n.has(key):
        n.require(key, f"a 3 x 3 matrix in {unit}, by rows", example)
    value = n.data[key]
    fix = f"write e.g. {n.prefix}{key} = {example}"
    if not isinstance(value, list):
        got = type_name(value)
    elif len(value) != 3:
        got = f"{len(value)} rows"
    else:
        bad = [i for i, row in enumerate(value) if not (isinstance(row, list) and len(row) == 3)]
        got = ""
        if bad:
            row = value[bad[0]]
            got = f"row {bad[0]} is " + (f"{len(row)} entries" if isinstance(row, list) else type_name(row))
    if got:
        raise InputError(f"{n.name(key)} must be a 3 x 3 matrix in {unit} (3 rows of 3 numbers), got {show(value)} "
                         f"({got})", fix)
    return tuple(tuple(_finite_number(f"{n.name(key)}[{i}][{j}]", x, f" in {unit}", fix, fix) for j, x in enumerate(row))
                 for i, row in enumerate(value))


def _parse_initial_entry(raw, index: int):
    n = Node(raw, f"initial.{index}")
    n.check_keys(INITIAL_KEYS, "initial velocity")
    kind = n.string("kind", choices=tuple(INITIAL_KINDS))
    own = INITIAL_KINDS[kind]
    for key in n.data:
        if key not in INITIAL_COMMON and key not in own:
            users = [k for k, keys in INITIAL_KINDS.items() if key in keys]
            raise InputError(f"{n.name(key)}: key '{key}' is only used with kind = "
                             + " or ".join(f"'{u}'" for u in users) + f", not kind = '{kind}'",
                             f"remove {key}, or set kind = '{users[0]}'")
    name = n.string("name", "")
    nodes = _parse_selector(n.child("nodes"), "nodes selector") if n.has("nodes") else None
    if kind == "constant":
        return InitialVelocity(velocity=n.vector3("velocity", "m/s", example="[1.0, 0.0, 0.0]"), nodes=nodes, name=name)
    velocity = n.vector3("velocity", "m/s", (0.0, 0.0, 0.0), example="[0.0, 0.0, 0.0]")
    center = n.vector3("center", "m", (0.0, 0.0, 0.0), example="[0.0, 0.0, 0.0]")
    if kind == "linear":
        gradient = _matrix3(n, "gradient", "1/s", "[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]")
        return InitialVelocityField(gradient=gradient, velocity=velocity, center=center, nodes=nodes, name=name)
    omega = n.vector3("angular_velocity", "rad/s", example="[0.0, 0.0, 100.0]")
    return InitialRigidMotion(angular_velocity=omega, velocity=velocity, center=center, nodes=nodes, name=name)


def _parse_bodies(doc: dict) -> tuple:
    """[[bodies]]: tets with their own material (gdem_fracture.materials): a name, a tets selector and
    the [material] keys, checked as [material]'s are."""
    if "bodies" not in doc:
        return ()
    raw = doc["bodies"]
    if not isinstance(raw, list):
        raise InputError(f"bodies must be an array of tables, got {show(raw)} ({type_name(raw)})",
                         "write each body as a [[bodies]] section (double brackets)")
    out, names = [], set()
    for i, item in enumerate(raw):
        n = Node(item, f"bodies.{i}")
        n.check_keys(BODY_KEYS, "body")
        name = n.string("name", example='"ball"')
        if name in names or name == "material":
            raise InputError(f"two bodies are named '{name}'" if name in names else
                             "a body cannot be named 'material' (the name of the [material] part)",
                             "give every body its own name")
        names.add(name)
        if not n.has("tets"):
            raise InputError(f"body '{name}' has no tets selector", 'add tets = { group = "<volume group>" } '
                             "(or a box: tets whose four nodes it holds)")
        tets = _parse_selector(n.child("tets"), "tets selector")
        try:
            material = _parse_material({"material": {k: v for k, v in n.data.items() if k in MATERIAL_KEYS}})
        except InputError as exc:
            raise InputError(exc.problem.replace("[material] ", f"body '{name}' ").replace(
                "[material]", f"body '{name}'"), exc.fix.replace("[material]", f"[[bodies]] '{name}'")) from None
        out.append(BodySpec(name=name, tets=tets, material=material))
    return tuple(out)


def _parse_initial(doc: dict) -> tuple:
    """[[initial]]: initial velocities (gdem_fracture.initial), applied at t = 0; they add up."""
    if "initial" not in doc:
        return ()
    raw = doc["initial"]
    if not isinstance(raw, list):
        raise InputError(f"initial must be an array of tables, got {show(raw)} ({type_name(raw)})",
                         "write each initial velocity as an [[initial]] section (double brackets)")
    return tuple(_parse_initial_entry(item, i) for i, item in enumerate(raw))


def _parse_time(doc: dict) -> TimeSpec:
    n = Node(doc["time"], "time")
    n.check_keys(TIME_KEYS)
    end = n.number("end", "s", gt=0.0, example="4.0e-4", meaning="the simulated duration in s")
    dt = None
    if n.has("dt"):
        if isinstance(n.data["dt"], str):
            if n.data["dt"] != "auto":
                raise InputError(f"[time] dt = {show(n.data['dt'])} is not a number or \"auto\"", 'write dt = "auto" or a time step in s, e.g. dt = 1.0e-8')
        else:
            dt = n.number("dt", "s", gt=0.0, le=end, example='1.0e-8 or "auto"')
    safety = n.number("safety_factor", "", 0.9, gt=0.0, le=1.0, example="0.9")
    output_interval = n.number("output_interval", "s", min(1.0e-6, end), gt=0.0, le=end, example="1.0e-6")
    mass_dt = n.number("mass_scaling_dt", "s", None, gt=0.0, le=end, example="1.0e-7") \
        if n.has("mass_scaling_dt") else None
    return TimeSpec(end=end, dt=dt, safety_factor=safety, output_interval=output_interval, mass_scaling_dt=mass_dt)


def _parse_output(doc: dict) -> OutputSpec:
    if "output" not in doc:
        return OutputSpec()
    n = Node(doc["output"], "output")
    n.check_keys(OUTPUT_KEYS)
    sections = ()
    if n.has("sections"):
        value = n.data["sections"]
        if not isinstance(value, list):
            raise InputError(f"[output] sections must be a list of positions in m, got {show(value)} ({type_name(value)})", "write e.g. sections = [0.0, 0.25]")
        sections = tuple(n._number_value(f"sections[{i}]", x, "m", "0.25") for i, x in enumerate(value))
    axis = AXES[n.string("section_axis", "z", choices=("x", "y", "z"))]
    field_interval = n.number("field_interval", "s", 0.0, ge=0.0, example="1.0e-5")
    plots = n.boolean("plots", True)
    progress = n.boolean("progress", True)
    checkpoint = n.number("checkpoint_interval", "s", 60.0, ge=0.0, example="60.0")
    gauges = []
    if n.has("gauges"):
        raw = n.data["gauges"]
        if not isinstance(raw, list) or not all(isinstance(g, dict) for g in raw):
            raise InputError("[output] gauges must be an array of tables [[output.gauges]]",
                             'write [[output.gauges]] with name, nodes = { ... }, direction = [1, 0, 0]')
        for i, g in enumerate(raw):
            gn = Node(g, "output", f"gauges.{i}.")
            gn.check_keys(GAUGE_KEYS, "gauge")
            name = gn.string("name", example='"cmod"', nonempty=True)
            a = _parse_selector(gn.child("nodes"), "nodes") if gn.has("nodes") else None
            pa = _gauge_points(gn, "point", "points")
            if a is None and not pa:
                gn.require("nodes", "the node set whose displacement is measured (or point = [x, y, z])",
                           "{ box = { ... } }")
            b = _parse_selector(gn.child("minus"), "minus") if gn.has("minus") else None
            pb = _gauge_points(gn, "minus_point", "minus_points")
            direction = gn.vector3("direction", "", example="[1.0, 0.0, 0.0]", nonzero=True)
            tol = gn.number("tolerance", "m", None, ge=0.0, example="1.0e-4") if gn.has("tolerance") else None
            gauges.append(Gauge(name=name, nodes=a, minus=b, direction=direction, points=pa, minus_points=pb,
                                tolerance=tol))
    return OutputSpec(sections=sections, section_axis=axis, field_interval=field_interval, plots=plots,
                      progress=progress, checkpoint_interval=checkpoint, gauges=tuple(gauges))


def _gauge_points(gn: Node, one: str, many: str) -> tuple:
    """A gauge's ``point = [x, y, z]`` or ``points = [[x, y, z], ...]`` (m), as a tuple of points."""
    if gn.has(one) and gn.has(many):
        raise InputError(f"{gn.where} has both '{one}' and '{many}'", f"give one point as {one} = [x, y, z], "
                         f"or several as {many} = [[x, y, z], ...]")
    if gn.has(one):
        return (gn.vector3(one, "m", example="[0.01, 0.0, 0.0]"),)
    if not gn.has(many):
        return ()
    value = gn.data[many]
    if not isinstance(value, list) or not value:
        raise InputError(f"{gn.name(many)} must be a non-empty list of points [x, y, z] in m, got {show(value)} "
                         f"({type_name(value)})", f"write e.g. {gn.prefix}{many} = [[0.01, 0.0, 0.0], [0.01, 0.0, 0.05]]")
    return tuple(Node({f"{many}[{j}]": p}, gn.section, gn.prefix).vector3(f"{many}[{j}]", "m", example="[0.01, 0.0, 0.0]")
                 for j, p in enumerate(value))


def _parse_reference(doc: dict) -> ReferenceSpec:
    if "reference" not in doc:
        return ReferenceSpec()
    n = Node(doc["reference"], "reference")
    n.check_keys(REFERENCE_KEYS)
    kind = n.string("kind", "none", choices=("none", "semi_infinite_rod"))
    loaded_end = None
    if kind == "semi_infinite_rod" or n.has("loaded_end"):
        loaded_end = n.number("loaded_end", "m", example="0.5", meaning="axial coordinate (m) of the loaded end")
    section = n.number("section", "m", 0.0, example="0.0")
    return ReferenceSpec(kind=kind, loaded_end=loaded_end, section=section)


def _check_positions(mesh: MeshSpec, output: OutputSpec, reference: ReferenceSpec) -> None:
    """Output sections and reference positions must lie inside the rod (its extent is known
    before meshing: z from -L/2 to L/2, x and y within the radius); the sampler would otherwise
    silently move an outside section onto the rod's end face."""
    axis = output.section_axis
    name = "xyz"[axis]
    if mesh.generator == "rod":  # a file mesh's extent is known only once it is read
        half = 0.5 * (mesh.length if axis == 2 else mesh.diameter)
        tol = 1e-9 * max(mesh.length, mesh.diameter)
        inside = f"the rod spans {name} = {_g(-half)} .. {_g(half)} m"
        for i, x in enumerate(output.sections):
            if abs(x) > half + tol:
                raise InputError(f"[output] sections[{i}] = {_g(x)} m lies outside the rod ({inside})",
                                 f"give section positions with {_g(-half)} <= {name} <= {_g(half)} m")
        if reference.kind != "none":
            for key, x in (("loaded_end", reference.loaded_end), ("section", reference.section)):
                if x is not None and abs(x) > half + tol:
                    raise InputError(f"[reference] {key} = {_g(x)} m lies outside the rod ({inside})",
                                     f"give a position with {_g(-half)} <= {name} <= {_g(half)} m")


# ----------------------------------------------------------------------------- entry points
def parse_scenario(document: dict, base_dir: Path, source=None) -> Scenario:
    """Validate a scenario document (the dict of a TOML file) and build a :class:`Scenario`.

    ``base_dir`` is the folder relative file paths (mesh, tables) are resolved against;
    ``source`` is stored in ``Scenario.source``.
    """
    if not isinstance(document, dict):
        raise InputError(f"a scenario document must be a table of sections, got {type_name(document)}", "give a TOML file with [scenario], [mesh], [material] and [time] sections")
    document = copy.deepcopy(document)
    base_dir = Path(base_dir)
    for key in document:
        if not isinstance(key, str):
            raise InputError(f"the scenario has a section name {key!r} that is not text", "sections are names like [mesh]")
        if key not in SECTIONS:
            near = get_close_matches(key, SECTIONS, n=1, cutoff=0.6)
            if near:
                raise InputError(f"unknown section [{key_text(key)}]; did you mean [{near[0]}]?", f"rename it to [{near[0]}]")
            else:
                owners = [s for s, keys in (("scenario", SCENARIO_KEYS), ("mesh", MESH_COMMON + MESH_ROD + MESH_FILE), ("material", MATERIAL_KEYS), ("time", TIME_KEYS)) if key in keys]
                hint = f"put {key_text(key)} inside the [{owners[0]}] section" if owners else "valid sections: " + ", ".join(f"[{s}]" for s in SECTIONS)
            raise InputError(f"unknown section [{key_text(key)}]", hint)
    for key in REQUIRED_SECTIONS:
        if key not in document:
            raise InputError(f"section [{key}] is missing", f"add a [{key}] section (required: " + ", ".join(f"[{s}]" for s in REQUIRED_SECTIONS) + ")")

    name, description = _parse_scenario_section(document)
    mesh = _parse_mesh(document, base_dir)
    material = _parse_material(document)
    model = _parse_model(document)
    bond = _parse_bond(document, model, material, base_dir)
    failure = _parse_failure(document, model, bond, base_dir)
    contact = _parse_contact(document, model, material)
    loads = _parse_loads(document, base_dir)
    initial = _parse_initial(document)
    bodies = _parse_bodies(document)
    time = _parse_time(document)
    output = _parse_output(document)
    reference = _parse_reference(document)
    _check_positions(mesh, output, reference)
    return Scenario(
        name=name, description=description, mesh=mesh, material=material, model=model, bond=bond,
        loads=loads, time=time, output=output, reference=reference, failure=failure, initial=initial,
        contact=contact, bodies=bodies, source=Path(source) if source is not None else None, document=document,
    )


_POSITION = re.compile(r"\s*\(at line (\d+), column (\d+)\)\s*$")
_AT_END = re.compile(r"\s*\(at end of document\)\s*$")


def read_toml(path: Path) -> dict:
    """Read a TOML file; every failure is an InputError naming the file."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise InputError(f"scenario file '{path}' does not exist", "check the path (it is relative to the current folder)") from None
    except IsADirectoryError:
        raise InputError(f"scenario file '{path}' is a folder, not a file", "give the path of a .toml file") from None
    except UnicodeDecodeError as e:
        raise InputError(f"scenario file '{path}' is not UTF-8 text ({e.reason} at byte {e.start})", "save the file as UTF-8 text") from None
    except (OSError, ValueError) as e:
        raise InputError(f"cannot read scenario file '{path}': {e}", "check the path and the file permissions") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        message = str(e)
        m = _POSITION.search(message)
        if m:
            line, col = int(m.group(1)), int(m.group(2))
            detail = _POSITION.sub("", message)
            raise InputError(
                f"{path}: invalid TOML at line {line}, column {col}: {detail}",
                f"correct the TOML syntax at line {line}",
            ) from None
        if _AT_END.search(message):
            line = text.count("\n") + (0 if text.endswith("\n") else 1)
            raise InputError(
                f"{path}: invalid TOML at the end of the file (line {line}): {_AT_END.sub('', message)}",
                f"correct the TOML syntax at line {line}",
            ) from None
        raise InputError(f"{path}: invalid TOML: {message}", "correct the TOML syntax") from None


def load_scenario(path, overrides: Iterable[str] = ()) -> Scenario:
    """Read a scenario TOML file, apply ``--set`` overrides and validate it."""
    path = Path(path)
    document = read_toml(path)
    document = apply_overrides(document, overrides)
    try:
        source = path.resolve()
    except (OSError, RuntimeError):
        source = path
    scene = parse_scenario(document, source.parent, source=source)
    return dataclasses.replace(scene, overrides=tuple(str(o) for o in ([overrides] if isinstance(overrides, str)
                                                                       else overrides or ())))


__all__ = ["load_scenario", "parse_scenario", "read_toml"]
