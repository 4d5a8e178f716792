"""Scenario keys of the fracture scenarios: ``[[bond.regions]]`` (bonds with their own parameters,
e.g. a crack path) and gauges placed at coordinates (``point`` / ``points`` / ``minus_point``)."""
import copy
import tomllib
from pathlib import Path

import numpy as np
import pytest

from gdem_fracture.errors import InputError
from gdem_fracture.model_builder import build_model
from gdem_fracture.run import gauge_values, resolve_gauges
from gdem_fracture.scenario import load_scenario, parse_scenario
from gdem_fracture.scene import GroupSelector
from gdem_fracture.selectors import face_mask

ROOT = Path(__file__).resolve().parents[1]
SCEN = ROOT / "scenarios"
DCB = tomllib.loads((SCEN / "dcb_mode1_coarse.toml").read_text())


def _doc(**bond):
    d = copy.deepcopy(DCB)
    d["bond"].pop("regions", None)
    d["bond"].update(bond)
    return d


def _model(doc):
    return build_model(parse_scenario(doc, SCEN))


@pytest.fixture(scope="module")
def interface():
    """(model without regions, (n_bonds,) bool of the bonds on the interface group)."""
    m = _model(_doc())
    tri = m.system.mesh_node[m.system.assembly.bonds.nodes[:, 0, :]]
    return m, face_mask(m.mesh, tri, GroupSelector("interface"))


def _per_bond(model, name):
    v = model.system.law_parameters[name]
    return np.broadcast_to(np.asarray(v, float), (model.system.n_bonds,))


def test_the_scenario_region_makes_the_arms_stronger(interface):
    _, on = interface
    m = build_model(load_scenario(SCEN / "dcb_mode1_coarse.toml"))
    for name, base, bulk in (("strength_normal", 12e6, 48e6), ("G_Ic", 300.0, 1200.0), ("G_IIc", 1200.0, 4800.0)):
        v = _per_bond(m, name)
        assert np.all(v[on] == base) and np.all(v[~on] == bulk), name
    assert np.ndim(m.system.law_parameters["stiffness"]) == 0  # not in any region: one value


def test_later_regions_override_earlier_ones(interface):
    _, on = interface
    box = {"box": {"min": [0.05, -1.0, -1.0], "max": [1.0, 1.0, 1.0]}}
    m = _model(_doc(regions=[
        {"name": "arms", "faces": {"group": "interface"}, "outside": True, "parameters": {"strength_normal": 48e6}},
        {"name": "far", "faces": box, "parameters": {"strength_normal": 20e6}}]))
    v = _per_bond(m, "strength_normal")
    c = m.system.reference[:, m.system.assembly.bonds.nodes[:, 0, :]]  # (3, nb, 3) face node coordinates
    in_box = np.all(c[0] >= 0.05 - 1e-9, axis=1)
    assert np.all(v[in_box] == 20e6)  # the later region, on the interface and in the arms
    assert np.all(v[on & ~in_box] == 12e6) and np.all(v[~on & ~in_box] == 48e6)


def test_a_region_over_a_random_field_keeps_the_field_elsewhere(interface):
    _, on = interface
    field = {"distribution": "normal", "mean": 12e6, "std": 1e6, "seed": 3}
    plain = _model(_doc(strength_normal=field))
    m = _model(_doc(strength_normal=field, regions=[
        {"faces": {"group": "interface"}, "outside": True, "parameters": {"strength_normal": 48e6}}]))
    v, v0 = _per_bond(m, "strength_normal"), _per_bond(plain, "strength_normal")
    assert np.array_equal(v[on], v0[on]) and np.all(v[~on] == 48e6)


def test_regions_that_select_nothing_are_input_errors():
    with pytest.raises(InputError, match=r"regions.0 'x' \(box .*\): selects no interior face"):
        _model(_doc(regions=[{"name": "x", "faces": {"box": {"min": [1.0, 1.0, 1.0], "max": [2.0, 2.0, 2.0]}},
                              "parameters": {"G_Ic": 600.0}}]))
    with pytest.raises(InputError, match="every interior face is inside"):
        _model(_doc(regions=[{"faces": {"box": {"min": [-1.0, -1.0, -1.0], "max": [1.0, 1.0, 1.0]}},
                              "outside": True, "parameters": {"G_Ic": 600.0}}]))


def test_region_keys_are_validated():
    ok = parse_scenario(_doc(regions=[{"faces": {"group": "interface"}, "law": "bilinear",
                                       "parameters": {"stiffness": {"multiple_of_E": 50.0, "per_length": 0.002}}}]),
                        SCEN)
    assert ok.bond.regions[0].parameters == {"stiffness": pytest.approx(50 * 3e9 / 0.002)}  # same law: accepted
    for regions, msg in (
            ([{"faces": {"group": "interface"}, "parameters": {"sigma_c": 1.0}}], "has no parameter 'sigma_c'"),
            ([{"faces": {"group": "interface"}, "law": "exponential", "parameters": {"G_Ic": 1.0}}],
             "a region keeps the [bond] law ('bilinear')"),
            ([{"faces": {"group": "interface"}, "parameters": {"G_Ic": -1.0}}], "regions.0 parameters: bond law"),
            ([{"faces": {"group": "interface"}, "parameter": {"G_Ic": 1.0}}], "did you mean 'parameters'"),
            ({"faces": {"group": "interface"}}, "must be an array of tables")):
        with pytest.raises(InputError) as e:
            parse_scenario(_doc(regions=regions), SCEN)
        assert msg in e.value.problem + e.value.fix, e.value.problem
        assert "\n" not in e.value.problem


def test_no_regions_from_the_command_line():
    sc = load_scenario(SCEN / "petersson_beam_coarse.toml", ["bond.regions=[]"])
    assert sc.bond.regions == ()


def test_the_old_crack_path_flag_is_the_same_region():
    """``fracture_report --run ... --crack-path ligament --bulk-factor 4`` adds the region the
    scenario now carries (a scenario edit, no patch of the engine)."""
    from gdem_fracture.fracture_report import crack_path_overrides

    path = SCEN / "petersson_beam_coarse.toml"
    ov = ["bond.regions=[]"]
    ov += crack_path_overrides(path, ov, "ligament", 4.0)
    region = load_scenario(path, ov).bond.regions[0]
    own = load_scenario(path).bond.regions[0]
    assert (region.faces, region.outside, region.parameters) == (own.faces, own.outside, own.parameters)


# ----------------------------------------------------------------------------- gauges at points
def _gauge_doc(*gauges):
    d = _doc()
    d["output"]["gauges"] = list(gauges)
    return d


@pytest.fixture(scope="module")
def dcb_model():
    return _model(_doc())


def _resolve(model, *gauges):
    return resolve_gauges(model.system, parse_scenario(_gauge_doc(*gauges), SCEN).output.gauges)


def test_gauge_points_are_the_nodes_at_those_coordinates(dcb_model):
    m = dcb_model
    pts = m.mesh.points
    top = np.unique(np.asarray(m.mesh.groups["load_top"].entities))
    bot = np.unique(np.asarray(m.mesh.groups["load_bottom"].entities))
    (name, a, b, d), = _resolve(m, {"name": "opening", "points": [list(map(float, p)) for p in pts[top]],
                                    "minus_points": [list(map(float, p)) for p in pts[bot]],
                                    "direction": [0.0, 1.0, 0.0]})
    (_, a0, b0, _), = _resolve(m, {"name": "opening", "nodes": {"group": "load_top"},
                                   "minus": {"group": "load_bottom"}, "direction": [0.0, 1.0, 0.0]})
    assert np.array_equal(a, a0) and np.array_equal(b, b0)
    u = np.random.default_rng(0).normal(size=(3, m.system.n_nodes))
    assert gauge_values([(name, a, b, d)], u) == pytest.approx(gauge_values([(name, a0, b0, d)], u))


def test_a_point_off_the_nodes_needs_a_tolerance(dcb_model):
    m = dcb_model
    p = m.mesh.points[int(np.argmin(np.abs(m.mesh.points[:, 0] - 0.02) + np.abs(m.mesh.points[:, 1])))]
    off = [float(p[0]) + 1e-4, float(p[1]), float(p[2])]
    with pytest.raises(InputError, match=r"gauge 'g' point \[.*\]: the nearest node is at .* away"):
        _resolve(m, {"name": "g", "point": off, "direction": [1.0, 0.0, 0.0]})
    (_, a, _, _), = _resolve(m, {"name": "g", "point": off, "tolerance": 2e-4, "direction": [1.0, 0.0, 0.0]})
    assert np.allclose(m.system.reference[:, a].T, p)  # every particle copy of that mesh node
    # a selector and a point: the union
    (_, both, _, _), = _resolve(m, {"name": "g", "nodes": {"group": "load_top"}, "point": list(map(float, p)),
                                    "direction": [1.0, 0.0, 0.0]})
    (_, grp, _, _), = _resolve(m, {"name": "g", "nodes": {"group": "load_top"}, "direction": [1.0, 0.0, 0.0]})
    assert set(both) == set(grp) | set(a)


def test_gauge_point_keys_are_validated():
    for g, msg in (({"name": "g", "direction": [1.0, 0.0, 0.0]}, "nodes is missing"),
                   ({"name": "g", "points": [], "direction": [1.0, 0.0, 0.0]}, "must be a non-empty list"),
                   ({"name": "g", "points": [[0.0, 0.0]], "direction": [1.0, 0.0, 0.0]}, "points[0] must be a list of 3"),
                   ({"name": "g", "point": [0.0, 0.0, 0.0], "tolerance": -1.0, "direction": [1.0, 0.0, 0.0]},
                    "tolerance = -1 m is out of range")):
        with pytest.raises(InputError) as e:
            parse_scenario(_gauge_doc(g), SCEN)
        assert msg in e.value.problem, e.value.problem
