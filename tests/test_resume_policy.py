"""What a resumed run may change (gdem_fracture.resume_policy)."""
from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from gdem_fracture.errors import InputError
from gdem_fracture.resume_policy import (ALLOWED_KEYS, apply_resume_overrides, array_fingerprint, check_resume,
                                         differing_keys, merge_allowed)

ROOT = Path(__file__).resolve().parents[1]
DT = 2.5e-8          # the run's step: output_interval 1e-6 = 40 steps


def _doc() -> dict:
    return {
        "scenario": {"name": "bar", "description": "a bar"},
        "mesh": {"generator": "rod", "length": 0.1, "radius": 0.01, "element_size": 0.005},
        "material": {"density": 2789.0, "young_modulus": 7.28e10, "poisson_ratio": 0.33},
        "bond": {"law": "bilinear", "parameters": {"K": 1.0e15, "G_Ic": 100.0}},
        "loads": [{"name": "p", "kind": "traction", "time_function": {"kind": "constant", "value": 1.0}}],
        "time": {"end": 4.0e-5, "output_interval": 1.0e-6},
        "output": {"plots": True, "checkpoint_interval": 60.0},
    }


def _stored(doc: dict) -> dict:
    """The document as a checkpoint stores and reads it back (JSON)."""
    return json.loads(json.dumps(doc, default=str))


def test_an_unchanged_document_resumes():
    assert check_resume(_stored(_doc()), _doc(), dt=DT, checkpoint_time=2.0e-5) == []


def test_a_longer_end_is_accepted():
    new = _doc()
    new["time"]["end"] = 8.0e-5
    assert check_resume(_stored(_doc()), new, dt=DT, checkpoint_time=2.0e-5) == ["time.end"]
    assert check_resume(_stored(_doc()), new) == ["time.end"]  # no checkpoint time needed


def test_a_shorter_end_is_refused():
    new = _doc()
    new["time"]["end"] = 1.0e-5
    with pytest.raises(InputError) as err:
        check_resume(_stored(_doc()), new, dt=DT, checkpoint_time=2.0e-5)
    assert str(err.value) == ("resume would set time.end = 1e-05 s, not beyond the checkpoint at t = 2e-05 s. "
                              "Fix: extend it with --set time.end=<a time beyond 2e-05 s>.")
    with pytest.raises(InputError, match=r"resume would shorten time.end from 4e-05 s to 1e-05 s"):
        check_resume(_stored(_doc()), new)          # checkpoint time unknown: never shorter


def test_an_end_shorter_than_before_but_beyond_the_checkpoint_is_accepted():
    new = _doc()
    new["time"]["end"] = 3.0e-5
    assert check_resume(_doc(), new, dt=DT, checkpoint_time=2.0e-5) == ["time.end"]


def test_resuming_a_finished_run_is_refused():
    with pytest.raises(InputError, match=r"the run already reached its end time.end = 4e-05 s .*nothing to resume"):
        check_resume(_doc(), _doc(), dt=DT, checkpoint_time=4.0e-5)


def test_an_edited_material_is_refused_with_the_key_named():
    new = _doc()
    new["material"]["young_modulus"] = 7.0e10
    with pytest.raises(InputError) as err:
        check_resume(_stored(_doc()), new, dt=DT, checkpoint_time=2.0e-5)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith("resume would change material.young_modulus; only time.end (beyond the checkpoint), "
                          "output.checkpoint_interval, ")
    assert "may change on resume" in msg and "--out NEWDIR" in msg


def test_every_differing_key_is_named_in_one_line():
    new = _doc()
    new["material"]["young_modulus"] = 7.0e10
    new["bond"]["parameters"]["K"] = 72800.0
    new["loads"][0]["time_function"]["value"] = 2.0
    new["loads"].append({"name": "q"})
    del new["mesh"]["radius"]
    new["time"]["dt"] = 1e-8
    new["time"]["end"] = 1e-3                       # allowed: not named among the refused
    with pytest.raises(InputError) as err:
        check_resume(_doc(), new, dt=DT, checkpoint_time=2.0e-5)
    head = str(err.value).split(";")[0]
    assert head == ("resume would change mesh.radius, material.young_modulus, bond.parameters.K, "
                    "loads.0.time_function.value, loads.1, time.dt")


def test_the_free_output_keys_may_change():
    new = _doc()
    new["output"] = {"plots": False, "progress": False, "checkpoint_interval": 5.0, "field_interval": 1e-5}
    changed = check_resume(_doc(), new, dt=DT, checkpoint_time=2.0e-5)
    assert sorted(changed) == ["output.checkpoint_interval", "output.field_interval", "output.plots",
                               "output.progress"]
    other = _doc()
    other["output"]["sections"] = [0.0]             # changes what is recorded: refused
    with pytest.raises(InputError, match=r"resume would change output.sections;"):
        check_resume(_doc(), other, dt=DT, checkpoint_time=2.0e-5)


def test_the_output_interval_may_change_only_to_whole_steps_through_the_checkpoint():
    new = _doc()
    new["time"]["output_interval"] = 2.0e-6         # 80 steps, 2e-5 = 10 intervals
    assert check_resume(_doc(), new, dt=DT, checkpoint_time=2.0e-5) == ["time.output_interval"]
    new["time"]["output_interval"] = 1.01e-6        # 40.4 steps
    with pytest.raises(InputError, match=r"not a whole number of time steps dt = 2.5e-08 s"):
        check_resume(_doc(), new, dt=DT, checkpoint_time=2.0e-5)
    new["time"]["output_interval"] = 3.0e-6         # 120 steps, but 2e-5 is not on its grid
    with pytest.raises(InputError, match=r"do not pass through the checkpoint at t = 2e-05 s"):
        check_resume(_doc(), new, dt=DT, checkpoint_time=2.0e-5)
    new["time"]["output_interval"] = 2.0e-6
    with pytest.raises(InputError, match=r"time step is not known"):
        check_resume(_doc(), new)                   # dt unknown: refused


def test_the_default_output_interval_follows_the_end_and_is_checked():
    saved = _doc()
    del saved["time"]["output_interval"]
    saved["time"]["end"] = 5.0e-7                   # default interval = end = 5e-7 (20 steps)
    new = copy.deepcopy(saved)
    new["time"]["end"] = 4.0e-6                     # the default interval would become 1e-6
    with pytest.raises(InputError, match=r"time.output_interval \(its default follows time.end\) to 1e-06 s, "
                                         r"whose output times do not pass through the checkpoint at t = 5e-07 s. "
                                         r"Fix: keep time.output_interval = 5e-07"):
        check_resume(saved, new, dt=DT, checkpoint_time=5.0e-7)
    with pytest.raises(InputError, match=r"not a whole number of time steps"):
        check_resume(saved, new, dt=3.0e-8, checkpoint_time=3.0e-7)
    new["time"]["output_interval"] = 5.0e-7         # the fix: keep the interval explicitly
    assert check_resume(saved, new, dt=DT, checkpoint_time=5.0e-7) == ["time.end", "time.output_interval"]


def test_apply_resume_overrides_extends_and_refuses():
    saved = _stored(_doc())
    doc, changed = apply_resume_overrides(saved, ["time.end=8e-5", "output.plots=false"], dt=DT,
                                          checkpoint_time=2.0e-5)
    assert changed == ["time.end", "output.plots"]
    assert doc["time"]["end"] == 8e-5 and doc["output"]["plots"] is False
    assert saved["time"]["end"] == 4e-5             # the saved document is not modified
    with pytest.raises(InputError, match=r"^resume would change bond.parameters.K;"):
        apply_resume_overrides(saved, ["bond.parameters.K=72800"], dt=DT, checkpoint_time=2.0e-5)


def test_merge_allowed_takes_only_the_allowed_keys():
    new = _doc()
    new["time"]["end"] = 1e-4
    new["output"]["plots"] = False
    del new["output"]["checkpoint_interval"]        # back to its default
    new["material"]["density"] = 1.0                # not taken
    merged = merge_allowed(_doc(), new)
    assert merged["time"]["end"] == 1e-4 and merged["output"]["plots"] is False
    assert "checkpoint_interval" not in merged["output"]
    assert merged["material"]["density"] == 2789.0
    assert differing_keys(_doc(), merged) == ["time.end", "output.plots", "output.checkpoint_interval"]
    assert set(differing_keys(_doc(), merged)) <= set(ALLOWED_KEYS)


def test_a_shipped_scenario_round_trips_through_the_checkpoint_format():
    from gdem_fracture.scenario.loader import parse_scenario, read_toml

    path = ROOT / "scenarios" / "dcb_mode1_coarse.toml"
    doc = parse_scenario(read_toml(path), path.parent, source=path).document
    saved = _stored(doc)
    assert check_resume(saved, doc) == []
    new, changed = apply_resume_overrides(saved, [f"time.end={2 * doc['time']['end']}"])
    assert changed == ["time.end"]
    parse_scenario(new, path.parent, source=path)   # still a valid scenario


def test_values_compare_as_scenario_values():
    assert differing_keys({"a": 2}, {"a": 2.0}) == []
    assert differing_keys({"a": True}, {"a": 1}) == ["a"]
    assert differing_keys({"a": float("nan")}, {"a": float("nan")}) == []
    assert differing_keys({"a": [1, 2]}, {"a": (1, 2)}) == []
    assert differing_keys({"a": {"b": 1}}, {"a": 1}) == ["a"]
    assert differing_keys({}, {"output": {"plots": False}}) == ["output.plots"]


def test_array_fingerprint():
    p = np.arange(12.0).reshape(4, 3)
    t = np.array([[0, 1, 2, 3]])
    assert array_fingerprint(p, t) == array_fingerprint(p.copy(), t.copy())
    q = p.copy()
    q[0, 0] = 1e-300
    assert array_fingerprint(q, t) != array_fingerprint(p, t)
    assert array_fingerprint(p, t) != array_fingerprint(p, t.astype(np.int32))
