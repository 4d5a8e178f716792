"""[[bodies]]: tets with their own material (gdem_fracture/materials.py).

* the tets of each material push exactly as a scene made of that material alone does (two blocks
  that do not touch, aluminium and steel: forces, energies and masses to round-off);
* a body of the scene's own material changes nothing (bitwise the run without it);
* a bimaterial rod: a pulse meets a body four times stiffer (impedance ratio 2) and splits into a
  reflected and a transmitted pulse with the closed-form coefficients (velocity: R = (Z1 - Z2) /
  (Z1 + Z2) = -1/3, T = 2 Z1 / (Z1 + Z2) = 2/3);
* the stable step follows the stiffer body; bad input is one line.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import gdem_fracture as gf
from gdem_fracture.errors import InputError
from gdem_fracture.mesh.box import structured_box

ROOT = Path(__file__).resolve().parents[1]
A, N, GAP = 0.03, 3, 1.0e-4
ALU = gf.Material(density=2789.0, young_modulus=72.8e9, poisson_ratio=0.33)
STEEL = gf.Material(density=7850.0, young_modulus=210.0e9, poisson_ratio=0.29)
BOND = gf.Bond("linear_elastic", {"stiffness": 7.28e14})  # N/m^3 (a multiple of E would follow [material])
UPPER = gf.Box((-1.0, -1.0, A + GAP / 2), (1.0, 1.0, 1.0))


def two_blocks():
    m1 = structured_box((N, N, N), (A, A, A), (0.0, 0.0, 0.0))
    m2 = structured_box((N, N, N), (A, A, A), (0.0, 0.0, A + GAP))
    return np.vstack([m1.points, m2.points]), np.vstack([m1.tets, m2.tets + m1.points.shape[0]])


def system(kind, material, bodies=(), kinematics="corotational"):
    sim = gf.Simulation(mesh=two_blocks(), material=material, model=gf.Model(kind=kind, kinematics=kinematics),
                        bond=BOND if kind == "particles" else None, time=gf.Time(end=1e-6), bodies=bodies)
    return sim.build().system


@pytest.mark.parametrize("kind, kinematics", [("continuum", "corotational"), ("continuum", "small_strain"),
                                              ("particles", "corotational")])
def test_each_body_pushes_as_a_scene_of_its_material_alone(kind, kinematics):
    mixed = system(kind, ALU, (gf.Body("upper", tets=UPPER, material=STEEL),), kinematics)
    alu, steel = system(kind, ALU, (), kinematics), system(kind, STEEL, (), kinematics)
    upper = mixed.reference[2] > A + GAP / 2
    assert not mixed.tet_material.uniform and (mixed.tet_material.body == 1).sum() == mixed.n_tets // 2
    np.testing.assert_allclose(mixed.mass, np.where(upper, steel.mass, alu.mass), rtol=1e-14)
    rng = np.random.default_rng(2)
    u = rng.normal(0.0, 1e-5, (3, mixed.n_nodes))
    f_mixed, f_alu, f_steel = (np.zeros_like(u) for _ in range(3))
    e_mixed = mixed.forces(u, f_mixed, True).tet_strain
    alu.forces(u, f_alu, True)
    steel.forces(u, f_steel, True)
    expect = np.where(upper[None, :], f_steel, f_alu)
    assert np.abs(f_mixed - expect).max() < 1e-12 * np.abs(expect).max()
    lower_only, upper_only = u * ~upper, u * upper
    e_expect = alu.forces(lower_only, np.zeros_like(u), True).tet_strain + \
        steel.forces(upper_only, np.zeros_like(u), True).tet_strain
    assert e_mixed == pytest.approx(e_expect, rel=1e-12)


def test_a_body_of_the_scenes_own_material_changes_nothing():
    short = ["time.end=2e-5", "output.plots=false", "output.field_interval=0"]
    sim = gf.Simulation.from_toml(ROOT / "scenarios" / "thesis_rod_longitudinal.toml", short)
    plain = sim.run(progress=False)
    same = sim.replace(bodies=(gf.Body("half", tets=gf.Box((-1.0, -1.0, -1.0), (1.0, 1.0, 0.0)), material=sim.scene.material),))
    res = same.run(progress=False)
    assert res.summary["bodies"][1]["tets"] > 0 and res.summary["fused_step"] == plain.summary["fused_step"]
    for key in ("kinetic", "tet_strain", "bond", "balance_residual"):
        np.testing.assert_array_equal(plain.series[key], res.series[key], err_msg=key)
    np.testing.assert_array_equal(plain.sections["velocity"], res.sections["velocity"])


def test_a_pulse_splits_at_a_stiffer_body_by_the_impedance_ratio():
    """The thesis rod (continuum), its half z < 0 four times stiffer (c x 2, Z x 2); a short pulse
    (thesis pulse, scale 5: 28 us) from z = +0.5: the incident peak at z = +0.25, the reflected one
    there after 140 us, the transmitted one at z = -0.25 (before the free end's echo).
    Seen: R = -0.3382, T = 0.6774 (closed form -1/3, 2/3; the coarse mesh's dispersion)."""
    sim = gf.Simulation.from_toml(ROOT / "scenarios" / "thesis_rod_longitudinal.toml",
                                  ["model.kind=continuum", "time.end=1.65e-4", "output.plots=false",
                                   "output.field_interval=0", "loads.0.time_function.scale=5.0"])
    m = sim.scene.material
    stiff = gf.Body("stiff", tets=gf.Box((-1.0, -1.0, -1.0), (1.0, 1.0, 0.0)),
                    material=gf.Material(density=m.density, young_modulus=4.0 * m.young_modulus,
                                         poisson_ratio=m.poisson_ratio))
    res = sim.replace(bodies=(stiff,)).run(progress=False)
    assert not res.summary["fused_step"]
    t, vz = res.series["time"], res.sections["velocity"][:, :, 2]
    assert list(res.sections["positions"]) == [0.5, 0.25, 0.0, -0.25, -0.5]
    early, late = t < 1.4e-4, t >= 1.4e-4
    incident = vz[early, 1][np.argmax(np.abs(vz[early, 1]))]
    reflected = vz[late, 1][np.argmax(np.abs(vz[late, 1]))]
    transmitted = vz[:, 3][np.argmax(np.abs(vz[:, 3]))]
    assert reflected / incident == pytest.approx(-1.0 / 3.0, rel=0.03)
    assert transmitted / incident == pytest.approx(2.0 / 3.0, rel=0.03)
    assert np.abs(res.series["balance_residual"]).max() < 1e-3 * res.series["external_work"].max()


def test_the_stable_step_follows_the_stiffer_body():
    from gdem_fracture.stable_dt import stable_time_step

    stiff = gf.Material(density=ALU.density, young_modulus=4.0 * ALU.young_modulus, poisson_ratio=ALU.poisson_ratio)
    dt_alu = stable_time_step(system("continuum", ALU)).dt_stable
    dt_stiff = stable_time_step(system("continuum", stiff)).dt_stable
    dt_mixed = stable_time_step(system("continuum", ALU, (gf.Body("upper", tets=UPPER, material=stiff),))).dt_stable
    assert dt_stiff == pytest.approx(0.5 * dt_alu, rel=1e-6)  # c x 2 on the same mesh
    assert dt_mixed == pytest.approx(dt_stiff, rel=1e-6)  # the blocks do not touch: the stiff one's


@pytest.mark.parametrize("bodies, expect", [
    ((gf.Body("b", tets=gf.Box((5.0, 5.0, 5.0), (6.0, 6.0, 6.0)), material=STEEL),), "body 'b' (box min="),
    ((gf.Body("b", tets=UPPER, material=STEEL), gf.Body("c", tets=UPPER, material=ALU)),
     "body 'c' and body 'b' share 162 tets"),
    ((gf.Body("b", tets=UPPER, material=gf.Material(density=-1.0, young_modulus=1e9, poisson_ratio=0.3)),),
     "body 'b': material density must be a positive number"),
    ((gf.Body("b", tets=UPPER, material=STEEL), gf.Body("b", tets=UPPER, material=STEEL)), "body 1 needs a name"),
    (("steel",), "body 0 must be a gdem_fracture.Body"),
])
def test_bad_bodies_are_one_line(bodies, expect):
    with pytest.raises(InputError) as err:
        gf.Simulation(mesh=two_blocks(), material=ALU, model=gf.Model(kind="continuum"), time=gf.Time(end=1e-6),
                      bodies=bodies).build()
    assert expect in err.value.one_line() and "\n" not in err.value.one_line()


def test_bodies_section_reads_and_is_refused_where_not_supported():
    import tomllib

    from gdem_fracture.error_catalogue import DEFAULT_SCENARIO
    from gdem_fracture.scenario.loader import parse_scenario

    doc = tomllib.loads(DEFAULT_SCENARIO.read_text())
    doc["bodies"] = [{"name": "tip", "tets": {"box": {"min": [-1.0, -1.0, 0.4], "max": [1.0, 1.0, 1.0]}},
                      "density": 7850.0, "young_modulus": 210.0e9, "poisson_ratio": 0.29}]
    sc = parse_scenario(doc, DEFAULT_SCENARIO.parent)
    assert sc.bodies[0].name == "tip" and sc.bodies[0].material.young_modulus == 210.0e9
    bad = {**doc, "bodies": [{**doc["bodies"][0], "young_modulus": 210.0}]}
    with pytest.raises(InputError) as err:
        parse_scenario(bad, DEFAULT_SCENARIO.parent)
    assert err.value.one_line().startswith("body 'tip' young_modulus = 210 Pa")
    with pytest.raises(InputError, match="unknown key 'densty'"):
        parse_scenario({**doc, "bodies": [{**doc["bodies"][0], "densty": 1.0}]}, DEFAULT_SCENARIO.parent)
    with pytest.raises(InputError, match=r"\[\[bodies\]\] \(tets with their own material\) do not work with"):
        gf.Simulation(mesh=two_blocks(), material=ALU, model=gf.Model(kind="adaptive"),
                      bond=gf.Bond("camacho_ortiz", {"sigma_c": 1e6, "G_c": 10.0, "penalty": 1e15}), time=gf.Time(end=1e-6),
                      bodies=(gf.Body("upper", tets=UPPER, material=STEEL),)).build()
