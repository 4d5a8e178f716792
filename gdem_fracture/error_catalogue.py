"""Catalogue of bad inputs and the one-line message each one must produce.

Every :class:`Case` is data: which base scenario it starts from, the edits applied to that
scenario's parsed document or TOML text, the extra files it writes (broken meshes, CSV
tables), the CLI arguments, and a substring the ``gdem: error:`` line must contain.
``tests/test_bad_inputs.py`` runs every case through the CLI; ``docs/errors.md`` is
generated from it::

    python -m gdem_fracture.error_catalogue --write docs/errors.md

Base scenarios:

* ``rod``   -- ``scenarios/thesis_rod_longitudinal.toml`` as it is;
* ``block`` -- the same scenario on a small file mesh (``block.vtu``: a 20 x 20 x 1000 mm
  box of 480 tets, same extent as the rod, so the loads, sections and reference still fit);
  ``gdem check`` on it takes a fraction of a second.

Nothing here is evaluated either: edits are (dotted path, value) pairs, text edits are
(old, new) string replacements, files are literal text, a named mesh from ``MESHES`` or a named
user law file from ``LAWS`` (Python, which the cases that name it in ``[bond] law`` import, as
any law file is).
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import sys
import tempfile
import tomllib
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SCENARIO = ROOT / "scenarios" / "thesis_rod_longitudinal.toml"
SCENARIO_FILE = "scenario.toml"
COMMAND = "python -m gdem_fracture.error_catalogue --write docs/errors.md"


class _Delete:
    def __repr__(self):
        return "DELETE"


#: edit value meaning "remove this key"
DELETE = _Delete()


@dataclass(frozen=True)
class Case:
    """One bad input.

    id, description: name and one-line explanation.
    expect: substring the ``gdem: error:`` line must contain.
    base: "rod" (the default scenario) or "block" (the default scenario on the small block mesh).
    edit: ((dotted.path, value), ...) applied to the parsed document (value DELETE removes the
        key; an index equal to the array length appends). Without edits on the "rod" base the
        original file text is used as it is (line numbers match the file).
    replace: ((old, new), ...) applied to the TOML text after the edits (``old`` must occur once).
    files: ((name, content), ...) written next to the scenario; content is text, or
        "mesh:<kind>" for a mesh of :data:`MESHES`, "law:<kind>" for a user law file of
        :data:`LAWS`, or "dir:" for a folder.
    args: extra CLI arguments; "{dir}" is replaced by the case's folder.
    command: "check" or "run" ("run" gets --no-progress).
    scenario: the scenario path given to the CLI (relative to the case's folder).
    xfail: not empty = a known gap, the reason (the case is expected to fail its test).
    """

    id: str
    description: str
    expect: str
    base: str = "rod"
    edit: tuple = ()
    replace: tuple = ()
    files: tuple = ()
    args: tuple = ()
    command: str = "check"
    scenario: str = SCENARIO_FILE
    xfail: str = ""


# ----------------------------------------------------------------------------- meshes
def _block(n=(2, 2, 20)):
    from gdem_fracture.mesh.box import structured_box

    return structured_box(n, (0.02, 0.02, 1.0), (-0.01, -0.01, -0.5))


def _write(path: Path, points, cells, **kw):
    import meshio

    meshio.write(str(path), meshio.Mesh(points, cells, **kw), **({"file_format": "gmsh22", "binary": False}
                                                                   if path.suffix == ".msh" else {}))


def _mesh_block(path):
    b = _block()
    _write(path, b.points, [("tetra", b.tets)])


def _mesh_groups(path):
    """block with gmsh physical groups 'loaded_end' (top faces, dim 2) and 'body' (tets, dim 3)."""
    import numpy as np

    from gdem_fracture.mesh.checks import boundary_faces

    b = _block()
    faces, _, _ = boundary_faces(b.tets)
    top = faces[np.all(np.isclose(b.points[faces][:, :, 2], 0.5), axis=1)]
    _write(path, b.points, [("triangle", top), ("tetra", b.tets)],
           cell_data={"gmsh:physical": [np.full(len(top), 1), np.full(len(b.tets), 2)],
                      "gmsh:geometrical": [np.full(len(top), 1), np.full(len(b.tets), 1)]},
           field_data={"loaded_end": np.array([1, 2]), "body": np.array([2, 3])})


def _mesh_inverted(path):
    b = _block()
    t = b.tets.copy()
    t[[3, 7]] = t[[3, 7]][:, [1, 0, 2, 3]]
    _write(path, b.points, [("tetra", t)])


def _mesh_flat(path):
    """block plus one tet through 4 coplanar corner points of the bottom face."""
    import numpy as np

    b = _block()
    p = b.points
    corners = [int(np.flatnonzero(np.all(np.isclose(p, [x, y, -0.5]), axis=1))[0])
               for x, y in ((-0.01, -0.01), (0.01, -0.01), (0.01, 0.01), (-0.01, 0.01))]
    _write(path, p, [("tetra", np.vstack([b.tets, [corners]]))])


def _mesh_duplicate(path):
    import numpy as np

    b = _block()
    _write(path, b.points, [("tetra", np.vstack([b.tets, b.tets[5:6]]))])


def _mesh_coincident(path):
    """block cut at z = 0 into two halves that do not share nodes (coincident duplicates)."""
    import numpy as np

    b = _block()
    p, t = b.points, b.tets.copy()
    upper = p[t].mean(axis=1)[:, 2] > 0.0
    plane = np.flatnonzero(np.isclose(p[:, 2], 0.0))
    new = np.arange(len(p), len(p) + len(plane))
    remap = np.arange(len(p))
    remap[plane] = new
    t[upper] = remap[t[upper]]
    _write(path, np.vstack([p, p[plane]]), [("tetra", t)])


def _mesh_surface(path):
    import numpy as np

    from gdem_fracture.mesh.checks import boundary_faces

    b = _block()
    faces, _, _ = boundary_faces(b.tets)
    used = np.unique(faces)
    remap = np.full(len(b.points), -1)
    remap[used] = np.arange(len(used))
    _write(path, b.points[used], [("triangle", remap[faces])])


def _mesh_hexa(path):
    import numpy as np

    p = np.array([[x, y, z] for z in (-0.5, 0.5) for y in (-0.01, 0.01) for x in (-0.01, 0.01)], float)
    _write(path, p, [("hexahedron", np.array([[0, 1, 3, 2, 4, 5, 7, 6]]))])


def _mesh_tetra10(path):
    import numpy as np

    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float) * 0.01
    edges = [(0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3)]
    mid = np.array([(p[a] + p[b]) / 2 for a, b in edges])
    _write(path, np.vstack([p, mid]), [("tetra10", np.arange(10)[None, :])])


def _mesh_nan(path):
    import numpy as np

    b = _block()
    p = b.points.copy()
    p[4, 1] = np.nan
    _write(path, p, [("tetra", b.tets)])


MESHES = {
    "block": ("the 480-tet block (valid)", _mesh_block),
    "groups": ("the block with physical groups 'loaded_end' (top faces) and 'body' (tets), gmsh 2.2", _mesh_groups),
    "inverted": ("the block with 2 tets node-swapped (negative volume)", _mesh_inverted),
    "flat": ("the block plus one flat tet through 4 coplanar points", _mesh_flat),
    "duplicate": ("the block with one tet written twice", _mesh_duplicate),
    "coincident": ("the block cut at z = 0 into halves with duplicated coincident nodes", _mesh_coincident),
    "surface": ("the block's surface triangles only, no tets", _mesh_surface),
    "hexa": ("one hexahedron", _mesh_hexa),
    "tetra10": ("one 10-node (second-order) tet", _mesh_tetra10),
    "nan": ("the block with a NaN coordinate", _mesh_nan),
}

def _law_file(body: str, name: str) -> str:
    """A user law file (one stiffness parameter, no state) whose traction() is ``body``."""
    return ("import math\n\nfrom constitutive.law import Parameter, TractionSeparationLaw\n\n\n"
            "def traction(dn, ds1, ds2, stiffness):\n" + body + "\n\n\n"
            f"LAW = TractionSeparationLaw(name={name!r}, description='a misbehaving user law', parameters=("
            "Parameter('stiffness', 'N/m^3', 'stiffness K', minimum=0.0),), state=(), traction=traction, "
            "elastic_stiffness=lambda p: (p['stiffness'], p['stiffness']))\n")


#: user law files: kind -> (description for docs/errors.md, file text)
LAWS = {
    "raises": ("a user law whose traction() raises ValueError once an opening exceeds 1e-13 m", _law_file(
        "    if dn * dn + ds1 * ds1 + ds2 * ds2 > 1.0e-26:\n"
        "        raise ValueError('opening beyond the table of this law')\n"
        "    return stiffness * dn, stiffness * ds1, stiffness * ds2", "raising_law")),
    "nan": ("a user law whose traction() returns NaN once an opening exceeds 1e-13 m", _law_file(
        "    if dn * dn + ds1 * ds1 + ds2 * ds2 > 1.0e-26:\n"
        "        return math.nan, 0.0, 0.0\n"
        "    return stiffness * dn, stiffness * ds1, stiffness * ds2", "nan_law")),
    "not-compilable": ("a user law whose traction() multiplies a float by a list (numba cannot compile it)", _law_file(
        "    x = [dn, ds1]\n    return stiffness * x, stiffness * ds1, stiffness * ds2", "list_law")),
    "wrong-arity": ("a user law whose traction() returns 2 values instead of 3", _law_file(
        "    return stiffness * dn, stiffness * ds1", "short_law")),
}
_USER_LAW = (("bond.law", "file:law.py"),)
_SHORT_RUN = (("time.end", 2.0e-6), ("output.plots", False))

_BLOCK = (("mesh", {"generator": "file", "file": "block.vtu"}),)
_BLOCK_FILE = (("block.vtu", "mesh:block"),)
_VELOCITY = {"kind": "velocity", "name": "push", "direction": [0.0, 0.0, 1.0], "components": ["z"],
             "nodes": {"box": {"min": [1.0, 1.0, 1.0], "max": [2.0, 2.0, 2.0]}},
             "time_function": {"kind": "constant", "value": 1.0}}


def _line_of(text: str) -> int:
    for i, line in enumerate(DEFAULT_SCENARIO.read_text().splitlines(), start=1):
        if line.startswith(text):
            return i
    raise LookupError(text)


def _file_mesh(name, kind, **mesh):
    """(edit, files) of the block base with mesh file ``name`` of kind ``kind``."""
    return (("mesh", {"generator": "file", "file": name, **mesh}),), ((name, f"mesh:{kind}"),)


def _mesh_case(id, description, expect, kind, name=None, **kw):
    name = name or f"{kind}.vtu"
    edit, files = _file_mesh(name, kind)
    return Case(id, description, expect, base="rod", edit=edit + kw.pop("edit", ()), files=files, **kw)


_TABLE = (("loads.0.time_function", {"kind": "table", "file": "pulse.csv"}),)


def _table_case(id, description, expect, csv=None):
    """A case whose load's time function is the table pulse.csv, with the text ``csv`` (None: no file)."""
    return Case(id, description, expect, edit=_TABLE, files=() if csv is None else (("pulse.csv", csv),))


# ----------------------------------------------------------------------------- the cases
# one row per bad input: neighbouring rows alike in shape (Case(id, description, expect, edit=...)) by design
CASES: tuple[Case, ...] = (
    # --- the scenario file itself
    Case("toml-syntax", "TOML syntax error (a doubled '=')", f"invalid TOML at line {_line_of('density')}",
         replace=(("density = 2789.0", "density = = 2789.0"),)),
    Case("toml-unclosed-table", "TOML syntax error: a section header without ']'", "invalid TOML at line",
         replace=(("[time]", "[time"),)),
    Case("scenario-missing", "the scenario file does not exist", "does not exist", scenario="nope.toml"),
    Case("scenario-is-folder", "the scenario path is a folder", "is a folder, not a file",
         scenario="folder", files=(("folder", "dir:"),)),
    Case("scenario-not-utf8", "the scenario file is not UTF-8 text", "is not UTF-8 text",
         replace=(("Longitudinal wave", "Longitudinal wave \udcff"),)),
    Case("scenario-name-path", "a scenario name that is a path (it names the output folder results/<name>)",
         "cannot be a folder name", edit=(("scenario.name", "../elsewhere"),)),
    Case("scenario-name-control", "a scenario name with a NUL character", "cannot be a folder name",
         edit=(("scenario.name", "rod\u0000x"),)),
    # --- structure
    Case("unknown-section-typo", "misspelt section name", "did you mean [material]",
         replace=(("[material]", "[materal]"),)),
    Case("unknown-section", "a section the schema does not have", "unknown section [solver]",
         edit=(("solver", {"kind": "explicit"}),)),
    Case("key-outside-section", "a key written before any section header", "put density inside the [material] section",
         edit=(("density", 2789.0),)),
    Case("unknown-key-nearest", "misspelt key: the message names the nearest valid key", "did you mean 'density'",
         replace=(("density = 2789.0", "densty = 2789.0"),)),
    Case("unknown-key-bond", "a parameter the bond law does not have", "has no parameter 'strength'",
         edit=(("bond.strength", 1.0e6),)),
    Case("missing-section", "a required section is missing", "section [time] is missing", edit=(("time", DELETE),)),
    Case("missing-value", "a required value is missing", "[material] young_modulus is missing",
         edit=(("material.young_modulus", DELETE),)),
    Case("missing-end-time", "[time] end is missing", "[time] end is missing", edit=(("time.end", DELETE),)),
    Case("missing-bond-stiffness", "particle mode without the bond stiffness", "needs parameter 'stiffness'",
         edit=(("bond.stiffness", DELETE),)),
    Case("rod-needs-size", "rod generator without n_tets or element_size", "n_tets or element_size is missing",
         edit=(("mesh.n_tets", DELETE),)),
    Case("rod-both-sizes", "rod generator with both n_tets and element_size", "are both given",
         edit=(("mesh.element_size", 0.005),)),
    Case("key-of-other-variant", "a file-mesh key with the rod generator", "only used with generator = 'file'",
         edit=(("mesh.file", "rod.msh"),)),
    # --- types
    Case("type-number-as-string", "a number written in quotes", "[material] density must be a number in kg/m^3",
         edit=(("material.density", "2789.0"),)),
    Case("type-boolean-as-string", "a boolean written as text", "must be a boolean (true or false)",
         edit=(("mesh.optimize", "yes"),)),
    Case("type-integer-as-float", "a tet count with a fraction", "[mesh] n_tets must be an integer",
         edit=(("mesh.n_tets", 1931.5),)),
    Case("type-vector-length", "a direction with 2 components", "must be a list of 3 numbers",
         edit=(("loads.0.direction", [0.0, -1.0]),)),
    Case("type-section-as-value", "a section given as a single value", "[time] must be a table",
         edit=(("time", 4.0e-4),)),
    Case("not-finite", "a NaN value", "is not a finite number", edit=(("material.young_modulus", math.nan),)),
    # --- values and units
    Case("negative-density", "negative density", "[material] density = -2789 kg/m^3 is out of range",
         edit=(("material.density", -2789.0),)),
    Case("density-in-t-per-mm3", "density in t/mm^3 (the thesis's units)", "looks like t/mm^3",
         edit=(("material.density", 2.789e-9),)),
    Case("poisson-half", "Poisson's ratio 0.5 (incompressible)", "incompressible",
         edit=(("material.poisson_ratio", 0.5),)),
    Case("poisson-above-half", "Poisson's ratio above 0.5", "poisson_ratio = 0.6 is out of range (-1, 0.5)",
         edit=(("material.poisson_ratio", 0.6),)),
    Case("negative-young", "negative Young's modulus", "young_modulus = -7.28e+10 Pa is out of range",
         edit=(("material.young_modulus", -72.8e9),)),
    Case("young-in-mpa", "the unit trap: E given in MPa", "looks like a value in MPa",
         edit=(("material.young_modulus", 72800.0),)),
    Case("young-implausibly-large", "Young's modulus far above any solid's", "is implausibly large",
         edit=(("material.young_modulus", 72.8e18),)),
    Case("negative-stiffness", "negative bond stiffness", "parameter 'stiffness' = -7.28e+15 N/m^3 is out of range",
         edit=(("bond.stiffness", -7.28e15),)),
    Case("negative-stiffness-multiple", "negative multiple of E for the bond stiffness",
         "parameter 'stiffness' = -7.28e+15 N/m^3 is out of range",
         edit=(("bond.stiffness.multiple_of_E", -100.0),)),
    Case("stiffness-per-length-zero", "stiffness per_length = 0", "per_length = 0 m is out of range",
         edit=(("bond.stiffness.per_length", 0.0),)),
    Case("units-mm", "inconsistent units: units = \"mm\"", "units = \"mm\" is not supported",
         edit=(("scenario.units", "mm"),)),
    Case("negative-rod-length", "negative rod length", "[mesh] length = -1 m is out of range",
         edit=(("mesh.length", -1.0),)),
    Case("element-size-in-mm", "rod element size in mm", "is larger than the rod itself",
         edit=(("mesh.n_tets", DELETE), ("mesh.element_size", 5.0))),
    Case("unknown-law", "an unknown bond law name", "unknown bond law 'linear_elastc'; did you mean 'linear_elastic'",
         edit=(("bond.law", "linear_elastc"),)),
    Case("unknown-model-kind", "an unknown model kind", "[model] kind = \"fem\" is not one of",
         edit=(("model.kind", "fem"),)),
    Case("local-damping-above-one", "a local damping coefficient of 1 or more (it would reverse the force)",
         "[model] local_damping = 1.5 is out of range: it must be < 1", edit=(("model.local_damping", 1.5),)),
    Case("local-damping-negative", "a negative local damping coefficient",
         "[model] local_damping = -0.2 is out of range: it must be >= 0", edit=(("model.local_damping", -0.2),)),
    Case("stiffness-damping-negative", "a negative stiffness-proportional damping beta",
         "[model] stiffness_damping = -1e-07 s is out of range: it must be >= 0",
         edit=(("model.stiffness_damping", -1.0e-7),)),
    Case("kinetic-damping-as-number", "kinetic damping given as a number, not true or false",
         "[model] kinetic_damping must be a boolean", edit=(("model.kinetic_damping", 1),)),
    Case("kinetic-correction-alone", "the kinetic-damping correction without kinetic damping",
         "kinetic_damping_correction = true needs kinetic_damping = true",
         edit=(("model.kinetic_damping_correction", True),)),
    Case("unknown-time-function", "an unknown time-function kind", "did you mean 'half_sine'",
         edit=(("loads.0.time_function", {"kind": "halfsine", "amplitude": 1.0e6, "duration": 1.0e-5}),)),
    Case("time-function-missing-value", "a half-sine without duration", "time_function.duration is missing",
         edit=(("loads.0.time_function", {"kind": "half_sine", "amplitude": 1.0e6}),)),
    Case("dt-text", "a time step that is neither a number nor \"auto\"", "is not a number or \"auto\"",
         edit=(("time.dt", "fast"),)),
    Case("dt-above-end", "a time step longer than the run", "[time] dt = 0.001 s is out of range",
         edit=(("time.dt", 1.0e-3),)),
    Case("safety-factor-above-one", "safety factor above 1", "safety_factor = 1.5 is out of range",
         edit=(("time.safety_factor", 1.5),)),
    Case("duplicate-load-names", "two loads with the same name", "is already used by [loads.0]",
         edit=(("loads.1", {"kind": "traction", "name": "end pulse", "direction": [0.0, 0.0, 1.0],
                            "faces": {"plane": {"point": [0.0, 0.0, -0.5], "normal": [0.0, 0.0, 1.0]}},
                            "time_function": {"kind": "thesis_pulse"}}),)),
    Case("selector-empty", "a load selector with no box, plane or group", "selects nothing",
         edit=(("loads.0.faces", {}),)),
    Case("selector-two-kinds", "a load selector with both box and plane", "a selector takes exactly one",
         edit=(("loads.0.faces.plane", {"point": [0.0, 0.0, 0.5], "normal": [0.0, 0.0, 1.0]}),)),
    Case("box-min-above-max", "a selection box with min > max", "is above max in z",
         edit=(("loads.0.faces.box.max", [0.01, 0.01, 0.4]),)),
    Case("velocity-bad-component", "a velocity load component that is not x, y or z", "components are \"x\", \"y\", \"z\"",
         edit=(("loads.1", {**_VELOCITY, "components": ["w"]}),)),
    Case("reference-needs-end", "semi-infinite-rod reference without loaded_end", "[reference] loaded_end is missing",
         edit=(("reference.loaded_end", DELETE),)),
    Case("section-outside-rod", "an output section outside the rod", "[output] sections[1] = 2 m lies outside the rod",
         edit=(("output.sections", [0.5, 2.0]),)),
    Case("reference-section-outside-rod", "a reference section outside the rod", "[reference] section = -3 m lies outside the rod",
         edit=(("reference.section", -3.0),)),
    Case("reference-end-outside-rod", "a reference loaded end outside the rod", "[reference] loaded_end = 5 m lies outside the rod",
         edit=(("reference.loaded_end", 5.0),)),
    # --- overrides
    Case("override-no-equals", "a --set without '='", "has no '='", args=("--set", "material.density")),
    Case("override-no-section", "a --set without a section", "must name a section and a key",
         args=("--set", "density=2789")),
    Case("override-unknown-key", "a --set of a key that does not exist", "unknown key 'densty' in [material]; did you mean 'density'",
         args=("--set", "material.densty=2700")),
    Case("override-unknown-section", "a --set of a section that does not exist", "unknown section [materials]; did you mean [material]",
         args=("--set", "materials.density=2700")),
    Case("override-index", "a --set of a load that does not exist", "index 3 is out of range",
         args=("--set", "loads.3.kind=traction")),
    Case("override-into-value", "a --set of a key below a plain value", "is a value (2789.0), not a table",
         args=("--set", "material.density.value=1")),
    Case("override-bad-value", "a --set with a value of the wrong type", "[material] poisson_ratio must be a number",
         args=("--set", "material.poisson_ratio=0.3.3")),
    # --- files: time-function tables
    _table_case("table-missing", "a table time function whose CSV file does not exist", "time function table"),
    _table_case("table-not-increasing", "a time-function table with a time that goes backwards",
                "line 4: time 1e-06 is not greater than the previous time 2e-06", "t,value\n0,0\n2e-6,1e6\n1e-6,0\n"),
    _table_case("table-bad-row", "a time-function table with a malformed row", "line 3: malformed row '1e-6;1e6'",
                "t,value\n0,0\n1e-6;1e6\n2e-6,0\n"),
    _table_case("table-too-short", "a time-function table with one row", "needs at least 2 data rows",
                "t,value\n0,0\n"),
    # --- mesh files
    Case("mesh-file-missing", "the mesh file does not exist", "mesh file \"<dir>/nope.msh\" does not exist",
         edit=(("mesh", {"generator": "file", "file": "nope.msh"}),)),
    Case("mesh-file-corrupt", "the mesh file is not a mesh", "cannot read mesh file",
         edit=(("mesh", {"generator": "file", "file": "junk.msh"}),),
         files=(("junk.msh", "$MeshFormat\nthis is not a mesh\n$EndMeshFormat\n"),)),
    Case("mesh-file-empty", "the mesh file is empty", "cannot read mesh file",
         edit=(("mesh", {"generator": "file", "file": "empty.vtu"}),), files=(("empty.vtu", ""),)),
    Case("mesh-extension", "a mesh file of an unsupported format", "unsupported extension '.stl'",
         edit=(("mesh", {"generator": "file", "file": "rod.stl"}),), files=(("rod.stl", "solid rod\nendsolid rod\n"),)),
    Case("mesh-scale-zero", "mesh scale 0", "[mesh] scale = 0 is out of range",
         edit=(("mesh", {"generator": "file", "file": "block.vtu", "scale": 0.0}),), files=_BLOCK_FILE),
    _mesh_case("mesh-no-tets", "a surface mesh without tets", "has no linear tetrahedra (found: triangle)", "surface"),
    _mesh_case("mesh-hexahedra", "a hexahedral mesh", "has no linear tetrahedra (found: hexahedron)", "hexa"),
    _mesh_case("mesh-second-order", "second-order (10-node) tets", "second-order tetrahedra", "tetra10"),
    _mesh_case("mesh-inverted", "a mesh with inverted tets", "has 2 inverted tets", "inverted"),
    _mesh_case("mesh-zero-volume", "a mesh with a zero-volume tet", "1 zero-volume (degenerate) tets", "flat"),
    _mesh_case("mesh-duplicate-tets", "a mesh with a tet written twice", "has 1 duplicate tets", "duplicate"),
    _mesh_case("mesh-non-conforming", "two halves with duplicated coincident nodes", "is non-conforming", "coincident"),
    _mesh_case("mesh-nan-point", "a NaN coordinate", "has a non-finite coordinate", "nan"),
    # --- loads and selections on the mesh
    Case("load-no-faces", "a traction load whose box misses the body", "selects no surface face", base="block",
         edit=(("loads.0.faces.box", {"min": [1.0, 1.0, 1.0], "max": [2.0, 2.0, 2.0]}),)),
    Case("velocity-no-nodes", "a velocity load that selects no node", "velocity load 'push'", base="block",
         edit=(("loads.1", _VELOCITY),)),
    Case("group-missing", "a physical group that the mesh does not have", "the mesh has no physical group 'top'",
         base="block", edit=(("loads.0.faces", {"group": "top"}),)),
    Case("group-missing-fix", "a missing physical group: the fix must say what to do, not only list the groups",
         "Fix: name one of the mesh's physical groups", base="block", edit=(("loads.0.faces", {"group": "top"}),)),
    Case("group-misspelt", "a misspelt physical group: the nearest is named", "did you mean 'loaded_end'",
         edit=_file_mesh("groups.msh", "groups")[0] + (("loads.0.faces", {"group": "loaded_nd"}),),
         files=_file_mesh("groups.msh", "groups")[1]),
    Case("group-wrong-dimension", "a volume group used for a face load", "has dimension 3, a face load needs a surface group",
         edit=_file_mesh("groups.msh", "groups")[0] + (("loads.0.faces", {"group": "body"}),),
         files=_file_mesh("groups.msh", "groups")[1]),
    Case("dt-above-stable", "a user time step beyond the stability limit", "is above the stability limit",
         base="block", edit=(("time.dt", 1.0e-6),)),
    Case("section-outside-mesh-run", "an output section outside a file mesh (known only once the mesh is read)",
         "lies outside the body", base="block", command="run",
         edit=(("output.sections", [0.0, 2.0]), ("time.end", 1.0e-6), ("output.plots", False))),
    Case("section-outside-mesh-check", "the same, found by gdem check", "lies outside the body", base="block",
         edit=(("output.sections", [0.0, 2.0]),)),
    # --- initial conditions ([[initial]], gdem_fracture/initial.py)
    Case("initial-not-array", "initial velocities written as one [initial] table", "initial must be an array of tables",
         edit=(("initial", {"kind": "constant", "velocity": [1.0, 0.0, 0.0]}),)),
    Case("initial-unknown-kind", "an unknown kind of initial velocity",
         "[initial.0] kind = \"spin\" is not one of 'constant', 'linear', 'rigid'",
         edit=(("initial", [{"kind": "spin", "angular_velocity": [0.0, 0.0, 100.0]}]),)),
    Case("initial-unknown-key", "a key an initial velocity does not have", "unknown key 'omega' in [initial.0]",
         edit=(("initial", [{"kind": "rigid", "omega": [0.0, 0.0, 100.0]}]),)),
    Case("initial-key-of-other-kind", "a velocity gradient given to a rigid motion",
         "[initial.0] gradient: key 'gradient' is only used with kind = 'linear', not kind = 'rigid'",
         edit=(("initial", [{"kind": "rigid", "angular_velocity": [0.0, 0.0, 100.0],
                             "gradient": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]}]),)),
    Case("initial-missing-velocity", "a constant initial velocity without its velocity",
         "[initial.0] velocity is missing (3 numbers in m/s)", edit=(("initial", [{"kind": "constant"}]),)),
    Case("initial-velocity-length", "an initial velocity with 2 components",
         "[initial.0] velocity must be a list of 3 numbers in m/s, got [1.0, 0.0] (2 entries)",
         edit=(("initial", [{"kind": "constant", "velocity": [1.0, 0.0]}]),)),
    Case("initial-gradient-shape", "a velocity gradient of 2 rows, not 3 x 3",
         "[initial.0] gradient must be a 3 x 3 matrix in 1/s (3 rows of 3 numbers)",
         edit=(("initial", [{"kind": "linear", "gradient": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]}]),)),
    Case("initial-gradient-type", "a velocity gradient entry written as text",
         "[initial.0] gradient[1][1] must be a number in 1/s, got \"1\" (string)",
         edit=(("initial", [{"kind": "linear", "gradient": [[1.0, 0.0, 0.0], [0.0, "1", 0.0], [0.0, 0.0, 1.0]]}]),)),
    Case("initial-not-finite", "an angular velocity that is not finite",
         "[initial.0] angular_velocity[2] = inf is not a finite number",
         edit=(("initial", [{"kind": "rigid", "angular_velocity": [0.0, 0.0, math.inf]}]),)),
    Case("initial-no-nodes", "an initial velocity whose box holds no node", "initial velocity 'tip' (box min=",
         base="block", edit=(("initial", [{"kind": "constant", "name": "tip", "velocity": [1.0, 0.0, 0.0],
                                            "nodes": {"box": {"min": [1.0, 1.0, 1.0], "max": [2.0, 2.0, 2.0]}}}]),)),
    # --- general contact ([contact], gdem_fracture/contact.py)
    Case("contact-unknown-key", "a misspelt key of the [contact] section", "unknown key 'penalti' in [contact]; did you mean 'penalty'",
         edit=(("contact", {"penalti": 1.0e15}),)),
    Case("contact-negative-penalty", "a contact penalty below zero",
         "[contact] penalty = -1e+15 N/m^3 is out of range: it must be > 0", edit=(("contact", {"penalty": -1.0e15}),)),
    Case("contact-penalty-type", "a contact penalty written as text", "[contact] penalty must be a number in N/m^3",
         edit=(("contact", {"penalty": "stiff"}),)),
    Case("contact-skin-zero", "a contact skin of zero", "[contact] skin = 0 m is out of range: it must be > 0",
         edit=(("contact", {"skin": 0.0}),)),
    Case("contact-friction", "a negative friction coefficient",
         "[contact] friction = -0.3 is out of range: it must be >= 0",
         edit=(("contact", {"friction": -0.3}),)),
    # --- bodies of several materials ([[bodies]], gdem_fracture/materials.py)
    Case("body-modulus-units", "a body's Young's modulus in GPa", "body 'tip' young_modulus = 210 Pa",
         edit=(("bodies", [{"name": "tip", "tets": {"box": {"min": [-1.0, -1.0, 0.4], "max": [1.0, 1.0, 1.0]}},
                            "density": 7850.0, "young_modulus": 210.0, "poisson_ratio": 0.29}]),)),
    Case("body-no-tets", "a body whose box holds no tet", "body 'far' (box min=",
         edit=(("bodies", [{"name": "far", "tets": {"box": {"min": [5.0, 5.0, 5.0], "max": [6.0, 6.0, 6.0]}},
                            "density": 7850.0, "young_modulus": 210.0e9, "poisson_ratio": 0.29}]),)),
    # --- bond regions ([[bond.regions]]) and gauges at points
    Case("region-not-array", "[bond] regions given as a single table", "[bond] regions must be an array of tables",
         edit=(("bond.regions", {"faces": {"group": "ligament"}}),)),
    Case("region-other-law", "a bond region with another law", "a region keeps the [bond] law ('linear_elastic')",
         edit=(("bond.regions", [{"faces": {"box": {"min": [-1.0, -1.0, 0.0], "max": [1.0, 1.0, 1.0]}},
                                  "law": "bilinear", "parameters": {"stiffness": 1.0e15}}]),)),
    Case("region-unknown-parameter", "a bond region parameter the law does not have",
         "[bond] regions.0.parameters (bond law 'linear_elastic' has no parameter 'strength')",
         edit=(("bond.regions", [{"faces": {"box": {"min": [-1.0, -1.0, 0.0], "max": [1.0, 1.0, 1.0]}},
                                  "parameters": {"strength": 1.0e6}}]),)),
    Case("region-no-faces", "a bond region without its faces selector", "[bond] regions.0.faces is missing",
         edit=(("bond.regions", [{"parameters": {"stiffness": 1.0e15}}]),)),
    Case("region-empty-parameters", "a bond region with no parameters", "[bond] regions.0.parameters is empty",
         edit=(("bond.regions", [{"faces": {"group": "crack"}, "parameters": {}}]),)),
    Case("region-random-field", "a random field as a bond region parameter", "a region's parameters are numbers",
         edit=(("bond.regions", [{"faces": {"group": "crack"}, "parameters": {"stiffness": {
             "distribution": "normal", "mean": 7.0e15, "std": 1.0e14}}}]),)),
    Case("region-out-of-range", "a bond region parameter out of the law's range",
         "[bond] regions.0 parameters: bond law 'linear_elastic' parameter 'stiffness'",
         edit=(("bond.regions", [{"faces": {"group": "crack"}, "parameters": {"stiffness": -1.0}}]),)),
    Case("region-selects-nothing", "a bond region whose box holds no interior face", "selects no interior face",
         base="block", edit=(("bond.regions", [{"name": "stiff", "faces": {"box": {"min": [1.0, 1.0, 1.0],
                                                                                    "max": [2.0, 2.0, 2.0]}},
                                                "parameters": {"stiffness": 1.0e16}}]),)),
    Case("gauge-point-and-points", "a gauge with both point and points", "has both 'point' and 'points'",
         edit=(("output.gauges", [{"name": "g", "point": [0.0, 0.0, 0.5], "points": [[0.0, 0.0, 0.5]],
                                   "direction": [0.0, 0.0, 1.0]}]),)),
    Case("gauge-point-off-node", "a gauge point that is not at a mesh node",
         "gauge 'g' point [0.005, 0.0, 0.5]: the nearest node is at", base="block",
         edit=(("output.gauges", [{"name": "g", "point": [0.005, 0.0, 0.5], "direction": [0.0, 0.0, 1.0]}]),)),
    # --- plausibility before cost (gdem_fracture/plausibility.py): refused before anything big is allocated
    Case("dt-tiny", "a time step of 1e-30 s: 4e26 steps, refused before the mesh is built",
         "4e+26 steps to t = 0.0004 s with dt = 1e-30 s, more than the limit of 1e+09 steps",
         edit=(("time.dt", 1.0e-30),)),
    Case("stiffness-huge", "a bond stiffness of 1e300 N/m^3: about 1e146 steps, refused before the stable-step Lanczos",
         "steps to t = 0.0004 s with dt of about", edit=(("bond.stiffness", 1.0e300),)),
    Case("stiffness-unit-trap", "the unit trap: the thesis's bond_stiffness = 72800 (N/mm^3) read as N/m^3",
         "it looks like the unit trap", edit=(("bond.stiffness", 72800.0),)),
    Case("mesh-too-many-tets", "a rod generator asked for 1e7 tets, refused before meshing",
         "is asked for about 1e+07 tets", edit=(("mesh.n_tets", 10_000_000),)),
    # --- user laws: the law's fault, named (law, bond, opening, time), not blamed on dt or the mesh
    Case("user-law-not-compilable", "a user law numba cannot compile (found when the system is built)",
         "numba cannot compile its traction()", base="block", edit=_USER_LAW, files=(("law.py", "law:not-compilable"),)),
    Case("user-law-wrong-arity", "a user law returning 2 values instead of 3", "returns UniTuple(float64 x 2), not 3 numbers",
         base="block", edit=_USER_LAW, files=(("law.py", "law:wrong-arity"),)),
    Case("user-law-raises", "a user law that raises inside traction() during the run",
         "bond law 'raising_law' (file <dir>/law.py) raised ValueError: opening beyond the table of this law at bond",
         base="block", command="run", edit=_USER_LAW + _SHORT_RUN, files=(("law.py", "law:raises"),)),
    Case("user-law-nan", "a user law that returns NaN during the run (found at the next output step, replayed)",
         "bond law 'nan_law' (file <dir>/law.py) returned NaN (tn) at bond", base="block", command="run",
         edit=_USER_LAW + _SHORT_RUN, files=(("law.py", "law:nan"),)),
    # --- output
    Case("output-not-writable", "an output folder that cannot be created (a file is in the way)",
         "cannot write to the output folder", command="run", files=(("blocker", "a file\n"),),
         args=("--out", "{dir}/blocker/out")),
    Case("output-used", "an output folder that holds another run's results (a second run into it)",
         "holds another run's results (summary.json). Fix: pass --overwrite to replace them, or --out NEWDIR",
         base="block", command="run", edit=_SHORT_RUN, files=(("out", "dir:"), ("out/summary.json", "{}\n"))),
    Case("resume-and-scenario", "gdem run given both a scenario file and --resume DIR",
         "gdem run takes a scenario file or --resume DIR, not both", base="block", command="run",
         files=(("old", "dir:"),), args=("--resume", "{dir}/old")),
)


# ----------------------------------------------------------------------------- preparing a case
def _toml_value(v) -> str:
    from gdem_fracture.scenario.loader import key_text

    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if v != v else ("inf" if v > 0 else "-inf"))
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{key_text(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def dump_toml(doc: dict) -> str:
    """The scenario document as TOML text (top-level values, [sections], [[arrays of tables]])."""
    from gdem_fracture.scenario.loader import key_text

    def is_aot(v):
        return isinstance(v, list) and v and all(isinstance(x, dict) for x in v)

    lines = [f"{key_text(k)} = {_toml_value(v)}" for k, v in doc.items() if not (isinstance(v, dict) or is_aot(v))]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines += ["", f"[{key_text(k)}]"] + [f"{key_text(a)} = {_toml_value(b)}" for a, b in v.items()]
        elif is_aot(v):
            for item in v:
                lines += ["", f"[[{key_text(k)}]]"] + [f"{key_text(a)} = {_toml_value(b)}" for a, b in item.items()]
    return "\n".join(lines) + "\n"


def set_path(doc: dict, path: str, value) -> None:
    """Set (or with DELETE remove) the dotted ``path`` of ``doc`` in place (``value`` is copied)."""
    import copy

    value = value if value is DELETE else copy.deepcopy(value)
    parts = path.split(".")
    node = doc
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(node, list):
            j = int(part)
            if j == len(node):
                node.append({})
            if last:
                if value is DELETE:
                    del node[j]
                else:
                    node[j] = value
                return
            node = node[j]
        else:
            if last:
                if value is DELETE:
                    node.pop(part, None)
                else:
                    node[part] = value
                return
            node = node.setdefault(part, [] if parts[i + 1].isdigit() else {})


def scenario_text(case: Case) -> str:
    """The TOML text of the case's scenario."""
    original = DEFAULT_SCENARIO.read_text(encoding="utf-8")
    edits = (_BLOCK if case.base == "block" else ()) + tuple(case.edit)
    if edits:
        import copy

        doc = copy.deepcopy(tomllib.loads(original))
        for path, value in edits:
            set_path(doc, path, value)
        text = dump_toml(doc)
    else:
        text = original
    for old, new in case.replace:
        if text.count(old) != 1:
            raise ValueError(f"case {case.id}: {old!r} occurs {text.count(old)} times in the scenario text")
        text = text.replace(old, new)
    return text


def prepare(case: Case, folder: Path) -> list[str]:
    """Write the case's scenario and files into ``folder``; return the CLI argv."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / SCENARIO_FILE).write_bytes(scenario_text(case).encode("utf-8", "surrogateescape"))
    files = list(case.files)
    if case.base == "block":
        files = list(_BLOCK_FILE) + files
    for name, content in files:
        target = folder / name
        if content == "dir:":
            target.mkdir(exist_ok=True)
        elif content.startswith("mesh:"):
            MESHES[content[5:]][1](target)
        elif content.startswith("law:"):
            target.write_text(LAWS[content[4:]][1], encoding="utf-8")
        else:
            target.write_text(content, encoding="utf-8")
    argv = [case.command, str(folder / case.scenario)]
    if case.command == "run":
        argv.append("--no-progress")
        if "--out" not in case.args:
            argv += ["--out", str(folder / "out")]
    argv += [a.replace("{dir}", str(folder)) for a in case.args]
    return argv


@dataclass
class Outcome:
    code: int | None
    stdout: str
    stderr: str


def run_in_process(argv: list[str], cwd: Path) -> Outcome:
    """Run ``gdem_fracture.cli.main(argv)`` in ``cwd`` with captured output.

    An exception escaping main (an engine bug) is recorded as a traceback on stderr, code None.
    """
    import traceback

    from gdem_fracture import cli

    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = cli.main(argv)
            except SystemExit as exc:  # argparse
                code = exc.code if isinstance(exc.code, int) else 1
            except Exception:  # noqa: BLE001 - recorded, not hidden
                traceback.print_exc()
                code = None
    finally:
        os.chdir(old)
    return Outcome(code, out.getvalue(), err.getvalue())


def run_case(case: Case, folder: Path) -> Outcome:
    return run_in_process(prepare(case, folder), folder)


def normalise(text: str, folder: Path) -> str:
    """The message with the case's temporary folder written as <dir>."""
    folder = Path(folder)
    for f in sorted({str(folder.resolve()), str(folder)}, key=len, reverse=True):
        text = text.replace(f, "<dir>")
    return text


def trigger(case: Case) -> str:
    """What the case changes, as text (for docs/errors.md)."""
    from gdem_fracture.scenario.loader import show

    parts = []
    if case.base == "block":
        parts.append("on the block mesh")
    for path, value in case.edit:
        if path == "mesh" and isinstance(value, dict) and value.get("generator") == "file":
            parts.append(f"mesh.file = {show(value['file'])}" + "".join(
                f", mesh.{k} = {show(v)}" for k, v in value.items() if k not in ("generator", "file")))
        elif value is DELETE:
            parts.append(f"remove {path}")
        else:
            parts.append(f"{path} = {show(value, 80)}")
    for old, new in case.replace:
        parts.append(f"`{old}` -> `{new.encode('utf-8', 'backslashreplace').decode()}`")
    for name, content in case.files:
        if content.startswith("mesh:"):
            parts.append(f"{name}: {MESHES[content[5:]][0]}")
        elif content.startswith("law:"):
            parts.append(f"{name}: {LAWS[content[4:]][0]}")
        elif content == "dir:":
            parts.append(f"{name}: a folder")
        else:
            parts.append(f"{name}: {json.dumps(content)}")
    if case.scenario != SCENARIO_FILE:
        parts.append(f"scenario path `{case.scenario}`")
    if case.args:
        parts.append("`" + " ".join(a.replace("{dir}", "<dir>") for a in case.args) + "`")
    if case.command != "check":
        parts.append(f"(`gdem {case.command}`)")
    return "; ".join(parts)


# ----------------------------------------------------------------------------- docs/errors.md
def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def render(results) -> str:
    lines = [
        f"<!-- generated by `{COMMAND}`; do not edit -->",
        "# Bad inputs and their messages",
        "",
        f"Generated by `{COMMAND}`: every case of `gdem_fracture/error_catalogue.py` run through",
        "the CLI, with the message it actually printed. Every bad input ends with exit code 2 and one",
        "line `gdem: error: <problem>. Fix: <fix>.` on stderr, no traceback (`--debug` shows it).",
        "Unless said otherwise a case starts from `scenarios/thesis_rod_longitudinal.toml` and runs",
        "`gdem check`; \"the block mesh\" is a 480-tet 20 x 20 x 1000 mm box file mesh in its place;",
        "`<dir>` is the case's folder.",
        "",
        "| case | what triggers it | exit | message |",
        "|---|---|---|---|",
    ]
    for case, outcome, message in results:
        note = f" **(known gap: {case.xfail})**" if case.xfail else ""
        code = "traceback" if outcome.code is None else str(outcome.code)
        lines.append(f"| `{case.id}` | {_cell(case.description)}: {_cell(trigger(case))}{_cell(note)} | {code} "
                     f"| {_cell(message) if message else '(no error)'} |")
    lines.append("")
    return "\n".join(lines)


def collect(cases=CASES):
    """Run every case; [(case, outcome, normalised stderr)]."""
    results = []
    with tempfile.TemporaryDirectory(prefix="gdem-errors-") as tmp:
        for case in cases:
            folder = Path(tmp) / case.id
            outcome = run_case(case, folder)
            message = normalise(outcome.stderr.strip(), folder)
            if outcome.code is None:
                message = "UNHANDLED: " + message.splitlines()[-1]
            results.append((case, outcome, message))
    return results


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m gdem_fracture.error_catalogue",
                                description="run the bad-input catalogue and write docs/errors.md")
    p.add_argument("--write", metavar="FILE", help="write the markdown table to FILE (default: print it)")
    args = p.parse_args(argv)
    os.environ.setdefault("MPLBACKEND", "Agg")
    results = collect()
    text = render(results)
    bad = [c.id for c, o, m in results if not c.xfail and (o.code != 2 or c.expect not in m)]
    if args.write:
        Path(args.write).write_text(text, encoding="utf-8")
        print(f"wrote {args.write}: {len(results)} cases")
    else:
        sys.stdout.write(text)
    if bad:
        print("cases without the expected message: " + ", ".join(bad), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
