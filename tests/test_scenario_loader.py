"""Tests of the scenario loader: TOML -> validated Scenario, errors, overrides."""
from __future__ import annotations

import copy
import math
import sys
import tomllib
import types
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gdem_fracture.errors import InputError
from gdem_fracture.scenario import load_scenario, parse_scenario
from gdem_fracture.scene import (
    BoxSelector,
    Constant,
    GroupSelector,
    HalfSine,
    PlaneSelector,
    Scenario,
    SmoothRamp,
    Table,
    ThesisPulse,
    TractionLoad,
    VelocityLoad,
)
from gdem_fracture.scenario.overrides import apply_overrides, parse_override

THESIS_TOML = """\
[scenario]
name = "thesis_rod"
description = "Er 2013 aluminium rod, 100 x E bonds"

[mesh]
generator = "rod"
length = 1.0
diameter = 0.02
n_tets = 1931

[material]
density = 2789
young_modulus = 72.8e9
poisson_ratio = 0.33

[model]
kind = "particles"
kinematics = "corotational"

[bond]
law = "linear_elastic"
stiffness = { multiple_of_E = 100, per_length = 1.0e-3 }

[[loads]]
kind = "traction"
name = "pulse"
faces = { box = { min = [-1, -1, 0.5], max = [1, 1, 0.5] } }
direction = [0, 0, -1]
time_function = { kind = "thesis_pulse", scale = 1 }

[time]
end = 4.0e-4

[output]
sections = [0.25, 0.0, -0.25]

[reference]
kind = "semi_infinite_rod"
loaded_end = 0.5
"""

BASE = tomllib.loads(THESIS_TOML)


@pytest.fixture
def thesis_file(tmp_path):
    path = tmp_path / "thesis.toml"
    path.write_text(THESIS_TOML)
    return path


def parse(doc, base_dir=Path(".")):
    return parse_scenario(doc, base_dir)


# ----------------------------------------------------------------------------- valid documents
def test_thesis_rod_parses(thesis_file):
    s = load_scenario(thesis_file)
    assert isinstance(s, Scenario)
    assert s.name == "thesis_rod"
    assert s.mesh.generator == "rod" and s.mesh.n_tets == 1931 and s.mesh.element_size is None
    assert s.mesh.length == 1.0 and s.mesh.diameter == 0.02
    assert s.material.young_modulus == 72.8e9 and s.material.density == 2789.0
    assert isinstance(s.material.density, float)
    assert s.material.poisson_ratio == 0.33
    assert s.bond.law == "linear_elastic"
    assert s.bond.parameters["stiffness"] == pytest.approx(7.28e15, rel=1e-12)
    (load,) = s.loads
    assert isinstance(load, TractionLoad)
    assert load.faces == BoxSelector(lo=(-1.0, -1.0, 0.5), hi=(1.0, 1.0, 0.5))
    assert load.direction == (0.0, 0.0, -1.0)
    assert load.time_function == ThesisPulse(scale=1.0)
    assert load.name == "pulse"
    assert s.time.end == 4e-4 and s.time.dt is None and s.time.safety_factor == 0.9
    assert s.output.sections == (0.25, 0.0, -0.25) and s.output.section_axis == 2
    assert s.reference.kind == "semi_infinite_rod" and s.reference.loaded_end == 0.5
    assert s.source == thesis_file.resolve()
    assert s.document == BASE


def test_continuum_mode_keeps_a_validated_but_unused_bond_section():
    doc = copy.deepcopy(BASE)
    doc["model"] = {"kind": "continuum"}
    s = parse(doc)
    assert s.model.kind == "continuum" and s.bond.law == "linear_elastic"


def test_minimal_document_gets_defaults():
    doc = {
        "scenario": {"name": "c"},
        "mesh": {"generator": "rod", "element_size": 0.005},
        "material": {"density": 2789, "young_modulus": 7.28e10, "poisson_ratio": 0.33},
        "model": {"kind": "continuum"},
        "time": {"end": 1e-4, "dt": "auto"},
    }
    s = parse(doc)
    assert s.bond.parameters == {} and s.loads == ()
    assert s.time.dt is None and s.time.output_interval == 1e-6
    assert s.output.plots and s.output.progress and s.reference.kind == "none"
    assert s.model.kinematics == "corotational"


def test_velocity_load_plane_group_and_time_functions(tmp_path):
    doc = copy.deepcopy(BASE)
    doc["loads"] = [
        {
            "kind": "velocity",
            "nodes": {"plane": {"point": [0, 0, -0.5], "normal": [0, 0, 2]}},
            "direction": [0, 0, 1],
            "components": ["z"],
            "time_function": {"kind": "half_sine", "amplitude": 1, "duration": 1e-5},
        },
        {
            "kind": "traction",
            "faces": {"group": "top"},
            "direction": "inward_normal",
            "time_function": {"kind": "smooth_ramp", "value": 1e6, "duration": 1e-5, "start": 0},
        },
        {
            "kind": "velocity",
            "nodes": {"box": {"min": [0, 0, 0], "max": [0, 0, 0]}},
            "direction": [0, 0, 0],
            "time_function": {"kind": "constant", "value": 0},
        },
    ]
    s = parse(doc)
    v, t, fixed = s.loads
    assert isinstance(v, VelocityLoad) and v.components == (2,)
    assert v.nodes == PlaneSelector(point=(0.0, 0.0, -0.5), normal=(0.0, 0.0, 1.0), tolerance=1e-6)
    assert v.time_function == HalfSine(amplitude=1.0, duration=1e-5, start=0.0)
    assert t.faces == GroupSelector("top") and t.direction == "inward_normal"
    assert t.time_function == SmoothRamp(value=1e6, duration=1e-5, start=0.0)
    assert fixed.components == (0, 1, 2) and fixed.time_function == Constant(0.0)


def test_mesh_file_relative_to_scenario(tmp_path):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "rod.msh").write_text("$MeshFormat\n")
    doc = copy.deepcopy(BASE)
    doc["mesh"] = {"generator": "file", "file": "meshes/rod.msh", "scale": 1e-3, "fix_orientation": True}
    s = parse_scenario(doc, tmp_path)
    assert s.mesh.file == (tmp_path / "meshes" / "rod.msh").resolve()
    assert s.mesh.scale == 1e-3 and s.mesh.fix_orientation


def test_table_time_function_with_stub(tmp_path, monkeypatch):
    (tmp_path / "pulse.csv").write_text("t,v\n0,0\n1e-5,1\n")
    calls = []

    def fake_load_table_csv(path):
        calls.append(Path(path))
        return Table(times=(0.0, 1e-5), values=(0.0, 1.0), source=str(path))

    pkg = types.ModuleType("gdem_fracture.loads")
    mod = types.ModuleType("gdem_fracture.loads.time_functions")
    mod.load_table_csv = fake_load_table_csv
    monkeypatch.setitem(sys.modules, "gdem_fracture.loads", pkg)
    monkeypatch.setitem(sys.modules, "gdem_fracture.loads.time_functions", mod)
    doc = copy.deepcopy(BASE)
    doc["loads"][0]["time_function"] = {"kind": "table", "file": "pulse.csv", "hold_last": True}
    s = parse_scenario(doc, tmp_path)
    tf = s.loads[0].time_function
    assert calls == [(tmp_path / "pulse.csv").resolve()]
    assert tf.times == (0.0, 1e-5) and tf.hold_last is True


def test_table_time_function_real_reader(tmp_path):
    pytest.importorskip("gdem_fracture.loads.time_functions")
    (tmp_path / "pulse.csv").write_text("t,v\n0,0\n1e-5,1\n2e-5,0\n")
    doc = copy.deepcopy(BASE)
    doc["loads"][0]["time_function"] = {"kind": "table", "file": "pulse.csv"}
    tf = parse_scenario(doc, tmp_path).loads[0].time_function
    assert isinstance(tf, Table) and len(tf.times) == 3 and tf.hold_last is False
    (tmp_path / "bad.csv").write_text("t,v\n0,0\n")
    doc["loads"][0]["time_function"]["file"] = "bad.csv"
    with pytest.raises(InputError, match=r"\[loads\.0\] time_function\.file"):
        parse_scenario(doc, tmp_path)


# ----------------------------------------------------------------------------- overrides
def test_override_bond_multiple(thesis_file):
    s = load_scenario(thesis_file, ["bond.stiffness.multiple_of_E=10"])
    assert s.bond.parameters["stiffness"] == pytest.approx(7.28e14, rel=1e-12)
    assert s.document["bond"]["stiffness"]["multiple_of_E"] == 10


def test_overrides_values_strings_and_indices(thesis_file):
    s = load_scenario(
        thesis_file,
        [
            "mesh.n_tets=500",
            "loads.0.direction=[0,0,1]",
            "scenario.description=plain text without quotes",
            "time.dt=1e-8",
            "output.sections.1=0.1",
            "loads.1.kind=velocity",
            "loads.1.nodes={ group = 'bottom' }",
            "loads.1.direction=[0, 0, 0]",
            "loads.1.time_function={ kind = 'constant', value = 0 }",
        ],
    )
    assert s.mesh.n_tets == 500
    assert s.loads[0].direction == (0.0, 0.0, 1.0)
    assert s.description == "plain text without quotes"
    assert s.time.dt == 1e-8
    assert s.output.sections == (0.25, 0.1, -0.25)
    assert isinstance(s.loads[1], VelocityLoad) and s.loads[1].nodes == GroupSelector("bottom")


def test_override_generator_plain_string():
    doc = copy.deepcopy(BASE)
    doc["mesh"]["generator"] = "file"
    out = apply_overrides(doc, ["mesh.generator=rod"])
    assert out["mesh"]["generator"] == "rod" and doc["mesh"]["generator"] == "file"
    assert parse_override("a.b = true") == (["a", "b"], True)


def test_override_creates_unknown_key_is_caught(thesis_file):
    with pytest.raises(InputError, match=r"unknown key 'densty' in \[material\].*did you mean 'density'"):
        load_scenario(thesis_file, ["material.densty=1"])


@pytest.mark.parametrize(
    "override, message",
    [
        ("material.density", "has no '='"),
        ("density=2789", "must name a section and a key"),
        ("material..density=1", "is not a valid key"),
        ("=3", "must name a section and a key"),
        ("loads.x.kind=velocity", "must be an index"),
        ("loads.5.kind=velocity", "out of range"),
        ("material.density.value=3", "is a value"),
    ],
)
def test_bad_overrides(thesis_file, override, message):
    with pytest.raises(InputError, match=message):
        load_scenario(thesis_file, [override])


# ----------------------------------------------------------------------------- bad documents
def _set(path, value):
    def mutate(doc):
        node = doc
        for part in path[:-1]:
            node = node[part]
        node[path[-1]] = value

    return mutate


def _del(path):
    def mutate(doc):
        node = doc
        for part in path[:-1]:
            node = node[part]
        del node[path[-1]]

    return mutate


def _both(*mutations):
    def mutate(doc):
        for m in mutations:
            m(doc)

    return mutate


BAD = [
    ("unknown section", _set(["materail"], {}), r"unknown section \[materail\]; did you mean \[material\]\?"),
    ("unknown key", _set(["material", "densty"], 1.0), r"unknown key 'densty' in \[material\]; did you mean 'density'"),
    ("wrong type", _set(["material", "density"], "2789"), r"\[material\] density must be a number in kg/m\^3, got \"2789\" \(string\)"),
    ("bool is not a number", _set(["time", "end"], True), r"\[time\] end must be a number"),
    ("missing required key", _del(["material", "young_modulus"]), r"\[material\] young_modulus is missing"),
    ("missing section", _del(["time"]), r"section \[time\] is missing"),
    ("missing name", _del(["scenario", "name"]), r"\[scenario\] name is missing"),
    ("negative density", _set(["material", "density"], -2789), r"\[material\] density = -2789 kg/m\^3 is out of range"),
    ("nu 0.5", _set(["material", "poisson_ratio"], 0.5), r"\[material\] poisson_ratio = 0.5 is out of range \(-1, 0.5\).*incompressible"),
    ("nu -1", _set(["material", "poisson_ratio"], -1), r"poisson_ratio = -1 is out of range"),
    ("unit trap E", _set(["material", "young_modulus"], 72800), r"young_modulus = 72800 Pa .*MPa.*7\.28e\+10 Pa"),
    ("unit trap rho", _set(["material", "density"], 2.789e-9), r"density = 2\.789e-09 .*t/mm\^3"),
    ("huge density", _set(["material", "density"], 2.789e6), r"density = 2\.789e\+06 kg/m\^3 is implausibly large"),
    ("units mm", _set(["scenario", "units"], "mm"), r"\[scenario\] units = \"mm\".*SI \(m, kg, s, Pa, N\).*docs/units\.md"),
    ("negative stiffness", _set(["bond", "stiffness"], -1.0), r"\[bond\] .*'stiffness' = -1 N/m\^3 is out of range"),
    ("negative multiple", _set(["bond", "stiffness", "multiple_of_E"], -100), r"\[bond\] .*stiffness.* out of range"),
    ("unknown multiple key", _set(["bond", "stiffness", "per_lenght"], 1), r"unknown key 'per_lenght' in \[bond\] stiffness.*did you mean 'per_length'"),
    ("missing per_length", _del(["bond", "stiffness", "per_length"]), r"\[bond\] stiffness\.per_length is missing"),
    ("stiffness as string", _set(["bond", "stiffness"], "100E"), r"\[bond\] stiffness must be a number in N/m\^3"),
    ("unknown law", _set(["bond", "law"], "linear_elastik"), r"\[bond\] law: unknown bond law 'linear_elastik'.*did you mean 'linear_elastic'"),
    ("unknown bond parameter", _set(["bond", "stifness"], 1e15), r"unknown key 'stifness' in \[bond\].*did you mean 'stiffness'"),
    ("no bond in particles", _del(["bond"]), r"\[bond\] section is missing.*stiffness"),
    ("typo in bond with continuum", _both(_set(["model", "kind"], "continuum"), _set(["bond", "stifness"], 1.0)), r"unknown key 'stifness' in \[bond\]"),
    ("bad model kind", _set(["model", "kind"], "particle"), r"\[model\] kind = \"particle\" is not one of.*did you mean 'particles'"),
    ("two selector kinds", _set(["loads", 0, "faces", "group"], "top"), r"\[loads\.0\] faces has both 'box' and 'group'"),
    ("empty selector", _set(["loads", 0, "faces"], {}), r"\[loads\.0\] faces selects nothing"),
    ("box min > max", _set(["loads", 0, "faces", "box", "min"], [2, -1, 0.5]), r"\[loads\.0\] faces\.box\.min is above max in x"),
    ("zero plane normal", _set(["loads", 0, "faces"], {"plane": {"point": [0, 0, 0], "normal": [0, 0, 0]}}), r"faces\.plane\.normal .*zero vector"),
    ("negative tolerance", _set(["loads", 0, "faces"], {"plane": {"point": [0, 0, 0], "normal": [0, 0, 1], "tolerance": -1}}), r"faces\.plane\.tolerance = -1 m is out of range"),
    ("empty direction", _set(["loads", 0, "direction"], []), r"\[loads\.0\] direction must be a list of 3 numbers, got \[\] \(0 entries\)"),
    ("bad direction string", _set(["loads", 0, "direction"], "outward"), r"\[loads\.0\] direction = \"outward\" is not one of 'inward_normal'"),
    ("zero traction direction", _set(["loads", 0, "direction"], [0, 0, 0]), r"\[loads\.0\] direction .*zero vector"),
    ("unknown time function", _set(["loads", 0, "time_function", "kind"], "thesis_puls"), r"time_function\.kind = \"thesis_puls\".*did you mean 'thesis_pulse'"),
    ("key of other time function", _set(["loads", 0, "time_function", "duration"], 1.0), r"unknown key 'duration' in \[loads\.0\] time_function \(time function 'thesis_pulse'\)"),
    ("half sine negative duration", _set(["loads", 0, "time_function"], {"kind": "half_sine", "amplitude": 1, "duration": -1}), r"time_function\.duration = -1 s is out of range"),
    ("missing table file", _set(["loads", 0, "time_function"], {"kind": "table", "file": "nope.csv"}), r"time_function\.file = \"nope\.csv\": time function table \".*nope\.csv\" does not exist"),
    ("velocity key in traction", _set(["loads", 0, "components"], ["z"]), r"key 'components' is only used with kind = 'velocity'"),
    ("bad component", _both(_set(["loads", 0, "kind"], "velocity"), _del(["loads", 0, "faces"]), _set(["loads", 0, "nodes"], {"group": "a"}), _set(["loads", 0, "components"], ["w"])), r"\[loads\.0\] components has \"w\""),
    ("loads not an array", _set(["loads"], {"kind": "traction"}), r"loads must be an array of tables.*\[\[loads\]\]"),
    ("duplicate load name", lambda d: d["loads"].append(copy.deepcopy(d["loads"][0])), r"\[loads\.1\] name = \"pulse\" is already used"),
    ("missing mesh file", _set(["mesh"], {"generator": "file", "file": "missing.msh"}), r"\[mesh\] file = \"missing\.msh\": mesh file \".*missing\.msh\" does not exist"),
    ("file key with rod", _set(["mesh", "file"], "rod.msh"), r"key 'file' is only used with generator = 'file'"),
    ("n_tets and element_size", _set(["mesh", "element_size"], 0.005), r"n_tets and element_size are both given"),
    ("neither n_tets nor element_size", _del(["mesh", "n_tets"]), r"n_tets or element_size is missing"),
    ("n_tets float", _set(["mesh", "n_tets"], 1931.5), r"\[mesh\] n_tets must be an integer, got 1931\.5 \(float\)"),
    ("n_tets zero", _set(["mesh", "n_tets"], 0), r"\[mesh\] n_tets = 0 is out of range"),
    ("bad generator", _set(["mesh", "generator"], "cube"), r"\[mesh\] generator = \"cube\" is not one of 'rod', 'file'"),
    ("optimize not bool", _set(["mesh", "optimize"], "yes"), r"\[mesh\] optimize must be a boolean"),
    ("negative end", _set(["time", "end"], -1.0), r"\[time\] end = -1 s is out of range"),
    ("dt word", _set(["time", "dt"], "automatic"), r"\[time\] dt = \"automatic\" is not a number or \"auto\""),
    ("safety factor", _set(["time", "safety_factor"], 1.5), r"\[time\] safety_factor = 1\.5 is out of range: it must be <= 1"),
    ("output interval > end", _set(["time", "output_interval"], 1.0), r"\[time\] output_interval = 1 s is out of range: it must be <= 0\.0004"),
    ("nan end", _set(["time", "end"], math.nan), r"\[time\] end = nan is not a finite number"),
    ("section axis", _set(["output", "section_axis"], "w"), r"\[output\] section_axis = \"w\" is not one of"),
    ("sections not numbers", _set(["output", "sections"], ["a"]), r"\[output\] sections\[0\] must be a number"),
    ("reference missing loaded_end", _del(["reference", "loaded_end"]), r"\[reference\] loaded_end is missing"),
    ("section not a table", _set(["material"], 3), r"\[material\] must be a table"),
]


@pytest.mark.parametrize("mutate, message", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_documents(tmp_path, mutate, message):
    doc = copy.deepcopy(BASE)
    mutate(doc)
    with pytest.raises(InputError, match=message) as info:
        parse_scenario(doc, tmp_path)
    assert " Fix: " in str(info.value) and "\n" not in str(info.value)


def test_distinct_bad_documents_count():
    assert len({b[0] for b in BAD}) >= 20


def test_toml_syntax_error_names_file_and_line(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text('[scenario]\nname = "x"\n\n[material]\ndensity = \n')
    with pytest.raises(InputError, match=r"broken\.toml: invalid TOML at line 5, column \d+.*Fix: correct the TOML syntax at line 5"):
        load_scenario(path)


def test_toml_syntax_error_at_end(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text('[scenario]\nname = "x"\n[mesh')
    with pytest.raises(InputError, match=r"invalid TOML at the end of the file \(line 3\).*correct the TOML syntax at line 3"):
        load_scenario(path)


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        load_scenario(tmp_path / "nope.toml")
    with pytest.raises(InputError, match="is a folder"):
        load_scenario(tmp_path)
    (tmp_path / "bin.toml").write_bytes(b"\xff\xfe\x00")
    with pytest.raises(InputError, match="not UTF-8"):
        load_scenario(tmp_path / "bin.toml")


def test_document_is_not_mutated_and_not_evaluated(tmp_path):
    doc = copy.deepcopy(BASE)
    doc["scenario"]["description"] = "__import__('os').system('false')"
    before = copy.deepcopy(doc)
    s = parse_scenario(doc, tmp_path)
    assert doc == before and s.description == before["scenario"]["description"]
    s.document["scenario"]["name"] = "changed"
    assert doc["scenario"]["name"] == "thesis_rod"


# ----------------------------------------------------------------------------- property tests
NAMES = [
    "scenario", "mesh", "material", "model", "bond", "loads", "time", "output", "reference",
    "name", "generator", "rod", "file", "length", "diameter", "n_tets", "element_size", "density",
    "young_modulus", "poisson_ratio", "kind", "law", "stiffness", "multiple_of_E", "per_length",
    "faces", "nodes", "box", "plane", "group", "min", "max", "point", "normal", "tolerance",
    "direction", "components", "time_function", "thesis_pulse", "table", "end", "dt", "sections",
    "loaded_end", "semi_infinite_rod", "particles", "continuum", "rod.msh", "pulse.csv", "auto",
]
keys = st.one_of(st.sampled_from(NAMES), st.text(max_size=8))
leaves = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(),
    st.integers(min_value=-(10**400), max_value=10**400),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(NAMES),
    st.text(max_size=10),
)
values = st.recursive(
    leaves,
    lambda children: st.one_of(st.lists(children, max_size=4), st.dictionaries(keys, children, max_size=5)),
    max_leaves=25,
)
documents = st.dictionaries(keys, values, max_size=8)


@pytest.fixture(scope="module")
def files_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("scn")
    (d / "rod.msh").write_text("$MeshFormat\n")
    (d / "pulse.csv").write_text("t,v\n0,0\n1e-5,1\n")
    return d


def _check(doc, base_dir):
    try:
        result = parse_scenario(doc, base_dir)
    except InputError as e:
        assert e.problem and "\n" not in str(e)
    else:
        assert isinstance(result, Scenario)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(doc=documents)
def test_random_documents_only_raise_input_error(files_dir, doc):
    _check(doc, files_dir)


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


ALL_PATHS = [p for p in _paths(BASE) if p]


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(edits=st.lists(st.tuples(st.sampled_from(ALL_PATHS), values, st.booleans()), min_size=1, max_size=3))
def test_mutated_thesis_documents_only_raise_input_error(files_dir, edits):
    doc = copy.deepcopy(BASE)
    for path, value, delete in edits:
        node = doc
        try:
            for part in path[:-1]:
                node = node[part]
            if delete and isinstance(node, dict):
                del node[path[-1]]
            else:
                node[path[-1]] = value
        except (KeyError, IndexError, TypeError):
            continue
    _check(doc, files_dir)


def test_override_creates_loads_array(tmp_path):
    doc = copy.deepcopy(BASE)
    del doc["loads"]
    out = apply_overrides(doc, ["loads.0.kind=traction", "loads.0.faces.group=top", "loads.0.direction=inward_normal",
                                "loads.0.time_function.kind=thesis_pulse"])
    s = parse_scenario(out, tmp_path)
    assert s.loads[0].faces == GroupSelector("top") and s.loads[0].direction == "inward_normal"
