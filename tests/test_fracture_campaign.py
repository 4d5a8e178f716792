"""The fracture benchmark campaign (study.fracture_campaign): its cases are valid scenarios.

The campaign itself (hours of runs) is not run here; these checks are that every case it would
run parses, with the crack path of its base scenario carried into the law variants.
"""
import tomllib
from pathlib import Path

import pytest

from gdem_fracture.scenario import load_scenario, parse_scenario
from gdem_fracture.study import fracture_campaign as fc

SCEN = Path(__file__).resolve().parents[1] / "scenarios"
DOCS = {n: tomllib.loads((SCEN / n).read_text()) for n in fc.BASES}


@pytest.mark.parametrize("law", ["petersson_bilinear", "linear_softening", "bilinear", "exponential_softening"])
def test_law_variants_keep_the_crack_path(law):
    v = fc.law_variant(DOCS["petersson_beam_coarse.toml"], law)
    sc = parse_scenario(tomllib.loads(fc.to_toml(v)), SCEN)
    assert sc.bond.law == law and len(sc.bond.regions) == 1
    region = sc.bond.regions[0]
    assert region.outside and region.faces.name == "ligament"
    G, N, _ = fc._mode_one_of({"law": law, **sc.bond.parameters})
    Gb, Nb, _ = fc._mode_one_of({"law": law, **sc.bond.parameters, **region.parameters})
    assert (G, N) == pytest.approx((137.0, 3.3e6)) and (Gb, Nb) == pytest.approx((4 * 137.0, 4 * 3.3e6))


def test_every_case_parses():
    for name, _, scen, overrides, _ in fc.CASES:
        base, _, law = scen.partition("@")
        ov = fc._case_overrides(overrides, DOCS)
        if law:
            doc = tomllib.loads(fc.to_toml(fc.law_variant(DOCS[base], law)))
            from gdem_fracture.scenario.overrides import apply_overrides

            sc = parse_scenario(apply_overrides(doc, ov), SCEN)
        else:
            sc = load_scenario(SCEN / base, ov)
        assert (sc.bond.regions == ()) == (name == "petersson_coarse_one_law"), name
