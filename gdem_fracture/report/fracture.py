"""The fracture report of a finished notched-beam or DCB run.

``gdem run`` calls :func:`fracture_summary` at the end of every run: for a scene meshed by the
``notched_beam`` or ``dcb`` generator it analyses the run folder and writes

* a ``fracture`` block into ``summary.json`` and the same numbers into ``fracture_report.json``:
  errors against the references, the energy checks (ledger, dissipated energy against G_c x
  the crack area), the kinetic/internal energy ratio before the peak, the added mass, the
  damping work, where the crack started and how far it ran;
* with ``[output] plots = true``, the figures (:mod:`gdem_fracture.report.fracture_plots`):
  ``load_deflection.png``, ``load_cmod.png`` (notched beam), ``dcb_loglog.png``,
  ``crack_length.png``, ``energies.png`` and ``damage.png`` (3-D render of the bond damage).

References, always for the scene's own geometry:

* notched beam (three-point bending): :func:`gdem_fracture.reference.cohesive_beam.cohesive_reference`,
  the implicit computation of the same cohesive-crack model on the scene's span, depth,
  thickness, notch and material, with the law parameters of the ligament bonds; the published
  points of Petersson's beam (774 N at 0.365 mm, 598 N at 0.607 mm, code_aster ssnp166) only
  when the scene IS Petersson's beam (span, depth, notch depth, E, nu), otherwise the report
  says there is no published reference for this geometry;
* DCB: corrected beam theory (``reference.fracture``) for the scene's arms, crack and material,
  with the G_c of the interface bonds.

Adaptive runs (``model.kind = "adaptive"``: shared nodes, cohesive faces inserted at their
strength, :mod:`gdem_fracture.adaptive`) get the same report, with the same keys where they mean
the same: the load-deflection errors (Petersson's points, the implicit same-law reference with
the law of the ligament faces; DCB: the corrected-beam-theory peak, the propagation exponent),
the energy checks, the figures. What the particle report takes from the bonds comes from the
cohesive faces instead (their law state per face and node pair, from the last checkpoint):

* the crack path law (:func:`crack_path_law_faces`): the law of the faces of the path group;
  ``crack_path`` counts faces (``faces_on_path``, ``insertable_faces_on_path``, ...) instead of
  bonds;
* the crack's start, length and front (``crack_*``, the DCB's ``front``) from the insertion log
  instead of the deletion log (``crack_log``): an inserted face has reached its strength, so the
  crack is the cohesive crack, process zone included, where a deleted bond had separated; the
  separated crack is ``separated_crack_length_final_m``;
* instead of the deleted-bond energy (``n_deleted``, ``deleted_*``): :func:`_face_energy`, the
  energy the separated node pairs dissipated against G_c x their area (``separated_energy_ratio``)
  and what all cohesive pairs dissipated (``cohesive_*``, ``faces_dissipated_over_ledger``);
  ``deleted_interface_fraction`` (DCB) becomes ``inserted_interface_fraction``;
* the process zone (``ligament_profile`` and the keys of :func:`_process_zone`) from the faces
  of the ligament group (:func:`_face_process_zone`);
* ``damage.png`` (the body on the tet corners, coloured by the damage of the cohesive faces, the
  separated ones in gold) and ``crack_faces.png`` (the crack plane face-on, the faces coloured by
  the law's damage variable): :func:`fracture_plots.render_adaptive_damage_png`,
  :func:`fracture_plots.render_crack_faces_png`.

The report reads what it needs from the run folder (``summary.json``, ``results.h5``, the last
``checkpoint.h5`` and field snapshot). It needs a velocity load named ``load`` and a gauge named
``deflection`` (notched beam; a gauge ``cmod`` is used if present), or loads ``load_top`` and a
gauge ``opening`` (DCB). Run it again on a folder with ``python -m gdem_fracture.report.fracture
RUN_DIR``.
"""
from __future__ import annotations

import argparse
import inspect
import json
import math
import time
from pathlib import Path

import h5py
import numpy as np

from gdem_fracture.output.jsonable import jsonable
from gdem_fracture.reference.cohesive_beam import REFERENCE_MESH, cohesive_reference, reference_mesh, softening_of
from gdem_fracture.reference.fracture import (
    CHI_KANNINEN,
    PETERSSON,
    dcb_crack_length,
    dcb_initiation_load,
    dcb_load_displacement,
    fit_power_law,
    interpolate_curve,
    petersson_errors,
)

REPORT_NAME = "fracture_report.json"
#: mesh generator -> (kind of report, face group the crack runs along)
FRACTURE_GENERATORS = {"notched_beam": ("notched_beam", "ligament"), "dcb": ("dcb", "interface")}
#: the floors the full scenarios are held to
PETERSSON_TOLERANCE = 0.05
DCB_PEAK_TOLERANCE = 0.03
DCB_EXPONENT_TOLERANCE = 0.05


# ============================================================================ reading a run
def read_run(run_dir, summary: dict | None = None) -> dict:
    """Everything the reports need from a run folder (SI units); ``summary``: the run's summary
    dict if at hand (else summary.json is read)."""
    run_dir = Path(run_dir)
    summary = summary if summary is not None else json.loads((run_dir / "summary.json").read_text())
    data = {"dir": run_dir, "summary": summary}
    with h5py.File(run_dir / "results.h5", "r", locking=False) as f:
        raw = f["scenario"][()]
        data["scenario"] = json.loads(raw.decode() if isinstance(raw, bytes) else raw)
        src = str(f["scenario"].attrs.get("source", "") or "")
        data["source_dir"] = Path(src).parent if src else run_dir
        s = f["series"]
        for k in ("time", "kinetic", "tet_strain", "bond", "dissipated", "released", "contact", "damping",
                  "external_work", "balance_residual"):
            data[k] = s[k][...] if k in s else np.zeros_like(s["time"][...])
        data["reactions"] = s["reactions"][...]
        data["reaction_names"] = [str(n) for n in s["reactions"].attrs.get("names", [])]
        data["gauges"] = s["gauges"][...]
        data["gauge_names"] = [str(n) for n in s["gauges"].attrs.get("names", [])]
        for group in ("deletions", "insertions"):
            data[group] = {k: f[group][k][...] for k in f[group]} if group in f else {}
        kind = f["system"].attrs.get("kind") if "system" in f else None
    kind = kind.decode() if isinstance(kind, bytes) else kind
    data["mode"] = str(kind or summary.get("mode") or data["scenario"].get("model", {}).get("kind", "particles"))
    return data


def is_adaptive(data) -> bool:
    return data.get("mode") == "adaptive"


def failure_log(data) -> dict:
    """The run's failure log: the deletion log (particles: a bond deleted when its damage reached
    one) or the insertion log (adaptive: a cohesive face inserted when it reached its strength);
    columns time, x, y, z (face centroid, reference coordinates), ..."""
    return data["insertions"] if is_adaptive(data) else data["deletions"]


def crack_front(log: dict, t: np.ndarray, a0: float, h: float, L: float):
    """The DCB crack front a(t) at the times ``t`` from a failure log (``failure_log``: the
    largest x of the deleted bonds / inserted faces on the mid-plane y = h so far, a0 before any);
    returns (front, order, on): ``order`` sorts the log by time, ``on`` marks the sorted rows on
    the mid-plane."""
    front = np.full(np.shape(t), a0)
    if not log or not len(log.get("time", [])):
        empty = np.zeros(0, dtype=np.int64)
        return front, empty, empty.astype(bool)
    order = np.argsort(log["time"], kind="stable")
    on = np.abs(log["y"][order] - h) < 1e-6 * max(L, h)
    tt, xx = log["time"][order][on], log["x"][order][on]
    if tt.size:
        run_max = np.maximum.accumulate(xx)
        k = np.searchsorted(tt, t, side="right")
        front = np.where(k > 0, np.maximum(a0, run_max[np.maximum(k - 1, 0)]), a0)
    return front, order, on


def load_curve(data, load_name: str) -> np.ndarray:
    """Force (N) the named velocity-load set applies to the body, along its load direction."""
    if load_name not in data["reaction_names"]:
        raise KeyError(f"no velocity load named {load_name!r} in {data['reaction_names']}")
    doc_loads = [ld for ld in data["scenario"].get("loads", []) if ld.get("name") == load_name]
    d = np.asarray(doc_loads[0]["direction"], float) if doc_loads else np.array([0.0, 1.0, 0.0])
    d = d / np.linalg.norm(d)
    return data["reactions"][:, data["reaction_names"].index(load_name), :] @ d


def gauge(data, name: str) -> np.ndarray:
    if name not in data["gauge_names"]:
        raise KeyError(f"no gauge named {name!r} in {data['gauge_names']}")
    return data["gauges"][:, data["gauge_names"].index(name)]


def _load_and_gauge(data, load_name: str, gauge_name: str, what: str):
    """(load curve, gauge curve) the ``what`` report is read from, or a ValueError saying which is missing."""
    try:
        return load_curve(data, load_name), gauge(data, gauge_name)
    except KeyError as exc:
        raise ValueError(f"the {what} report needs a velocity load named '{load_name}' and a gauge named "
                         f"'{gauge_name}' ({exc.args[0]})") from None


def internal_energy(data) -> np.ndarray:
    return data["tet_strain"] + data["bond"] + data["contact"]


def kinetic_ratio(data, until: int | None = None, threshold: float = 0.01) -> float:
    """max kinetic / internal energy over the records with internal energy above ``threshold`` x
    its maximum, up to record ``until``: the report's pre-peak figure (the engine's own
    ``quasi_static.kinetic_ratio_max`` judges against the running maximum from 20 % on)."""
    U = internal_energy(data)
    k = data["kinetic"]
    n = len(U) if until is None else until + 1
    on = np.flatnonzero(U[:n] > threshold * U.max())
    return float(np.max(k[on] / U[on])) if on.size else math.nan


def generator_geometry(doc_mesh: dict) -> dict:
    """The [mesh] values of a built-in generator with the builder's defaults filled in."""
    import importlib

    from gdem_fracture.mesh import MESH_BUILDERS

    module, fn = MESH_BUILDERS[doc_mesh["generator"]]
    sig = inspect.signature(getattr(importlib.import_module(module), fn))
    return {**{k: p.default for k, p in sig.parameters.items()},
            **{k: v for k, v in doc_mesh.items() if k != "generator"}}


def _rebuild(data):
    """(scenario, model) of the run, rebuilt from its stored document (deterministic mesh)."""
    from gdem_fracture.model_builder import build_model
    from gdem_fracture.scenario import parse_scenario

    sc = parse_scenario(data["scenario"], data["source_dir"])
    return sc, build_model(sc)


# ============================================================================ the law on the crack path
def path_mask(system, mesh, group: str) -> np.ndarray:
    """(n_bonds,) bool: the bonds whose face is in face group ``group`` (the crack path)."""
    from gdem_fracture.scene import GroupSelector
    from gdem_fracture.selectors import face_mask

    tri = system.mesh_node[system.assembly.bonds.nodes[:, 0, :]]
    return face_mask(mesh, tri, GroupSelector(group))


def path_parameters(system, on: np.ndarray) -> tuple[dict, bool]:
    """(law parameters of the bonds ``on`` (their mean where they vary), True if they are uniform)."""
    out, uniform = {}, True
    for name, v in system.law_parameters.items():
        a = np.broadcast_to(np.asarray(v, dtype=np.float64), on.shape)[on]
        out[name] = float(a.mean()) if a.size else float(np.max(v))
        if a.size and np.ptp(a) > 1e-12 * max(abs(out[name]), 1e-300):
            uniform = False
    return out, uniform


def law_mode_one(law, params: dict) -> dict:
    """Mode-I fracture energy (J/m^2) and strength (Pa) of a bond law with ``params``."""
    G = float(law.fracture_energy(params, 1.0, 0.0, 0.0))
    for key in ("strength_normal", "sigma_c", "sigma_max", "strength"):
        if key in params:
            return {"law": law.name, "G_c": G, "strength": float(params[key]), "parameters": dict(params)}
    return {"law": law.name, "G_c": G, "strength": math.nan, "parameters": dict(params)}


def _law_on(system, on: np.ndarray) -> tuple[dict, bool, np.ndarray]:
    """(law_mode_one of the parameters on ``on``, uniform there, (n,) bool: differ from them)."""
    params, uniform = path_parameters(system, on)
    info = law_mode_one(system.law, params)
    off = np.zeros(on.shape, bool)
    for name, v in system.law_parameters.items():
        a = np.broadcast_to(np.asarray(v, dtype=np.float64), on.shape)
        off |= np.abs(a - params[name]) > 1e-12 * max(abs(params[name]), 1e-300)
    return info, uniform, off


def crack_path_law(system, mesh, group: str) -> dict:
    """The law on the crack path (face group ``group``) and how the other bonds differ."""
    on = path_mask(system, mesh, group)
    info, uniform, off = _law_on(system, on)
    info["crack_path"] = {"group": group, "bonds_on_path": int(on.sum()), "path_parameters_uniform": uniform,
                          "bonds_with_other_parameters": int((off & ~on).sum())}
    return info


# ============================================================================ adaptive runs: the cohesive faces
def face_path_mask(system, mesh, group: str) -> np.ndarray:
    """(n_faces,) bool: the adaptive system's interior faces (``system.topology`` order, the order
    of its per-face law parameters and state) in face group ``group`` (the crack path)."""
    from gdem_fracture.scene import GroupSelector
    from gdem_fracture.selectors import face_mask

    return face_mask(mesh, system.topology.vertices, GroupSelector(group))


def crack_path_law_faces(system, mesh, group: str, faces: dict | None = None) -> dict:
    """:func:`crack_path_law` of an adaptive system: the law on the faces of group ``group``, how
    the other faces' parameters differ, and where the law may be put: ``insertable_faces_*`` (an
    extrinsic law: the faces that were candidates for insertion at the start, i.e. still candidates
    or inserted during the run, from ``faces``), ``bonded_faces_*`` (an intrinsic law on its
    pre-designated faces), on and off the path."""
    on = face_path_mask(system, mesh, group)
    info, uniform, off = _law_on(system, on)
    insertable = system.candidate.astype(bool).copy()
    bonded = np.zeros(on.shape, bool)
    if faces is not None:
        insertable[faces["inserted"]] = True
        bonded[faces["bonded"]] = True
    info["crack_path"] = {"group": group, "faces_on_path": int(on.sum()), "path_parameters_uniform": uniform,
                          "faces_with_other_parameters": int((off & ~on).sum()),
                          "insertable_faces_on_path": int((insertable & on).sum()),
                          "insertable_faces_off_path": int((insertable & ~on).sum()),
                          "bonded_faces_on_path": int((bonded & on).sum()),
                          "bonded_faces_off_path": int((bonded & ~on).sum())}
    return info


def face_state(data, system) -> dict | None:
    """The cohesive faces of an adaptive run at its end, or None when they are not known.

    From the last ``checkpoint.h5`` (``history/``: the law state per face and node pair,
    ``live``, ``cracked``, ``node_of``; ``state/u``) when there is one, else from ``system``
    itself when it is the run's own system (it has run: the end state is in memory; no
    displacement then). Returns ``source`` ("checkpoint" / "run"), ``time``, ``law_state``
    (n_state, 3, n_faces), ``live`` (the faces carrying the law, in the order they got it:
    the pre-crack first, then the bonded faces, then the inserted ones), ``precracked``,
    ``bonded``, ``inserted`` (face ids), ``damage`` and ``dissipated`` ((3, n_faces): the law's
    damage variable and dissipated energy in J/m^2 per node pair, None if the law has none),
    ``u_corners`` ((4 T, 3) displacement of the tet corners, the order of the field snapshots, or
    None)."""
    fs = None
    ck = _read_end_checkpoint(data["dir"])
    if ck is not None:
        h = ck["history"]
        if "live" in h and "law_state" in h and "node_of" in h:
            node_of = h["node_of"].astype(np.int64)
            u = ck["u"]
            fs = {"source": "checkpoint", "time": float(ck["time"]), "law_state": h["law_state"],
                  "live": h["live"].astype(np.int64),
                  "u_corners": u[:, node_of].T if u.size and u.shape[1] > node_of.max() else None}
    if fs is None and getattr(system, "_calls", 0) > 0:
        fs = {"source": "run", "time": float(data["time"][-1]), "law_state": system.state_old.copy(),
              "live": system.live.copy(), "u_corners": None}
    if fs is None:
        return None
    names = list(system.law.state_names)
    st, live = fs["law_state"], fs["live"]
    n_pre, n_bonded = int(system.n_precracked), int(system.n_bonded)
    nf = system.n_faces
    fs.update({
        "precracked": live[:n_pre], "bonded": live[n_pre:n_pre + n_bonded], "inserted": live[n_pre + n_bonded:],
        "damage": st[system._damage_index, :, :nf] if system._damage_index >= 0 else None,
        "dissipated": st[names.index("dissipated"), :, :nf] if "dissipated" in names else None,
    })
    return fs


def face_damage(fs: dict | None, system, G_c: float, measure: str = "damage", precracked: float = 1.0) -> np.ndarray:
    """(3, n_faces) per node pair: ``measure`` = "damage" (the law's damage variable
    ``damage_state``) or "energy" (dissipated / G_c, clipped to [0, 1], where the law keeps the
    dissipated energy, else its damage variable); pre-cracked faces count ``precracked``, faces
    without the law 0."""
    out = np.zeros((3, system.n_faces))
    if fs is None:
        return out
    if measure == "energy" and fs["dissipated"] is not None and G_c > 0:
        out[:] = np.clip(fs["dissipated"] / G_c, 0.0, 1.0)
    elif fs["damage"] is not None:
        out[:] = fs["damage"]
    out[:, fs["precracked"]] = precracked
    return out


def _face_energy(data, system, fs: dict | None, G_c: float) -> dict:
    """The adaptive equivalent of :func:`_deleted_bond_energy`: what the cohesive node pairs
    dissipated, from their law state at the end (:func:`face_state`), each pair with the lumped
    area face area / 3. The pairs counted (``cohesive_pairs``): those of the faces inserted during
    the run or bonded from the start, and the pre-crack's pairs that restarted as cohesive (a
    pre-crack pair whose shared vertex split later, when a face next to it was inserted, starts
    from the traction that keeps the forces continuous, ``adaptive.continuity``: dissipated > 0 or
    damage < 1; the other pre-crack pairs are open from the start and dissipate nothing).

    * ``separated_*``: the pairs whose damage reached one (what a deletion is to a bond);
      ``separated_energy_ratio`` = their dissipated energy / (G_c x their area), 1 when every
      separated pair dissipated exactly G_c (the law's own check, as ``deleted_energy_ratio``);
    * ``cohesive_*``: all of them, the process zone included; ``cohesive_dissipated_over_Gc_area``
      <= 1 is the share of their G_c spent so far;
    * ``faces_dissipated_over_ledger``: every face's dissipated energy over the ledger's
      ``dissipated`` at the last record (1: the state and the ledger agree)."""
    log = data["insertions"]
    out = {"n_inserted": int(len(log.get("time", ()))), "n_precracked": int(system.n_precracked),
           "n_bonded": int(system.n_bonded)}
    if fs is None:
        out["face_state"] = "unavailable (no checkpoint.h5)"
        return out
    out.update({"face_state_from": fs["source"], "face_state_time_s": fs["time"]})
    W, D = fs["dissipated"], fs["damage"]
    if W is None or D is None:
        return out
    a3 = np.broadcast_to(system.face_area[None, :] / 3.0, W.shape)
    pairs = np.zeros(W.shape, bool)
    pairs[:, np.concatenate([fs["bonded"], fs["inserted"]])] = True
    pre = fs["precracked"]
    restarted = (W[:, pre] > 0.0) | (D[:, pre] < 1.0)
    pairs[:, pre] = restarted
    sep = pairs & (D >= 1.0)
    w = W * a3
    area, sep_area = float(a3[pairs].sum()), float(a3[sep].sum())
    ledger = float(data["dissipated"][-1])
    total = float(w.sum())
    out.update({
        "cohesive_faces": int(pairs.any(axis=0).sum()), "cohesive_pairs": int(pairs.sum()),
        "precrack_pairs_restarted": int(restarted.sum()),
        "cohesive_area_m2": area, "cohesive_dissipated_J": float(w[pairs].sum()),
        "G_c_x_cohesive_area_J": G_c * area,
        "cohesive_dissipated_over_Gc_area": float(w[pairs].sum() / (G_c * area)) if area > 0 else math.nan,
        "faces_dissipated_J": total,
        "faces_dissipated_over_ledger": total / ledger if ledger > 0 else math.nan,
        "n_separated_faces": int((sep.all(axis=0) & pairs.all(axis=0)).sum()), "n_separated_pairs": int(sep.sum()),
        "separated_area_m2": sep_area, "separated_dissipated_J": float(w[sep].sum()),
        "G_c_x_separated_area_J": G_c * sep_area,
        "separated_energy_ratio": float(w[sep].sum() / (G_c * sep_area)) if sep_area > 0 else math.nan,
    })
    return out


def _face_process_zone(system, fs: dict | None, G_c: float, geom: dict, on: np.ndarray) -> dict:
    """The adaptive equivalent of :func:`_process_zone`: the same keys, from the faces of the
    ligament group (``on``) at the end of the run: dissipated / G_c (mean of the face's three
    node pairs; its damage variable for a law without the dissipated energy) against height,
    and ``separated_crack_length_final_m``: the highest ligament face all of whose pairs
    separated, above the notch tip (the insertion log gives the cohesive crack's tip instead)."""
    if fs is None:
        return {}
    a = geom["notch_depth"]
    W = fs["dissipated"]
    if W is not None:
        frac = np.clip(W.mean(axis=0) / G_c, 0.0, 1.0)
        energy = (W * (system.face_area / 3.0)[None, :]).sum(axis=0)
    elif fs["damage"] is not None:
        frac = fs["damage"].mean(axis=0)
        energy = np.zeros(system.n_faces)
    else:
        return {}
    y = system.face_centroid[:, 1]
    order = np.argsort(y[on], kind="stable")
    yl, fl = y[on][order], frac[on][order]
    sep = on & (fs["damage"] >= 1.0).all(axis=0) if fs["damage"] is not None else np.zeros(on.shape, bool)
    return dict(_ligament_profile(fs["time"], yl, fl, a, float(energy[on].sum()), float(energy.sum())),
                separated_crack_length_final_m=float(y[sep].max() - a) if sep.any() else 0.0)


# ============================================================================ energies from the log
def _read_end_checkpoint(run_dir) -> dict | None:
    """The run's last checkpoint (``checkpoint.read_checkpoint``: a distributed run's parts put
    back together), or None without one."""
    from gdem_fracture.checkpoint import NAME, read_checkpoint

    return read_checkpoint(run_dir) if (Path(run_dir) / NAME).exists() else None


def _checkpoint_state(run_dir):
    ck = _read_end_checkpoint(run_dir)
    if ck is None:
        return None
    return {"time": float(ck["time"]), "u": ck["u"], "law_state": ck["history"]["law_state"],
            "active": ck["history"]["active"]}


def _deleted_bond_energy(data, system, G_c: float) -> dict:
    """Energy the deleted bonds dissipated vs G_c x their area (the law's own check)."""
    d = data["deletions"]
    if not d or len(d.get("bond", [])) == 0:
        return {"n_deleted": 0}
    ids = d["bond"].astype(np.int64)
    area = system.assembly.bonds.area[ids]
    dis = d["dissipated"]
    return {"n_deleted": int(ids.size), "deleted_area_m2": float(area.sum()),
            "deleted_dissipated_J": float(dis.sum()), "G_c_x_deleted_area_J": float(G_c * area.sum()),
            "deleted_energy_ratio": float(dis.sum() / (G_c * area.sum()))}


def _common(data, ip: int) -> dict:
    s = data["summary"]
    ext = float(data["external_work"][-1])
    return {
        "kinetic_ratio_prepeak": kinetic_ratio(data, ip),
        "added_mass_fraction": (s.get("mass_scaling") or {}).get("added_fraction", 0.0),
        "damping_alpha": s.get("damping_alpha", 0.0),
        "damping_work_J": float(data["damping"][-1]),
        "damping_work_over_external": float(data["damping"][-1] / ext) if ext else math.nan,
        "energy_balance_error": s.get("energy_balance_error"),
        "dissipated_J": float(data["dissipated"][-1]),
        "wall_time_s": s.get("wall_time_s"), "n_steps": s.get("n_steps"), "n_tets": s.get("n_tets"),
        "dt": s.get("dt"), "loop_time_s": s.get("loop_time_s"),
    }


# ============================================================================ notched beam
def published_reference(geom: dict, E: float, nu: float) -> dict:
    """Is this beam Petersson's (the published points apply)? {"available", "reason" | "source"}."""
    P = PETERSSON
    for name, value, ref in (("span", geom["span"], P["span"]), ("depth", geom["depth"], P["depth"]),
                             ("notch_depth", geom["notch_depth"], P["notch_depth"]),
                             ("young_modulus", E, P["E"]), ("poisson_ratio", nu, P["nu"])):
        if abs(float(value) - ref) > 1e-6 * abs(ref):
            return {"available": False, "reason": f"no published reference for this geometry: {name} = {float(value):g}, "
                    f"Petersson's beam has {ref:g}"}
    if abs(float(geom.get("overhang", 0.0))) > 1e-6 * P["span"]:
        return {"available": False, "reason": f"no published reference for this geometry: overhang = "
                f"{float(geom['overhang']):g} m, Petersson's beam has none"}
    return {"available": True, "source": P["source"],
            "thickness_scale": float(geom["thickness"]) / P["thickness"]}


def _three_point_bending(doc: dict) -> str | None:
    """None if the scene is loaded like the implicit reference (the load_line pushed down, the
    bottom support lines held), else why not."""
    groups = {}
    for ld in doc.get("loads", []):
        sel = ld.get("nodes") or {}
        if ld.get("kind") == "velocity" and "group" in sel:
            groups[sel["group"]] = ld
    missing = [g for g in ("load_line", "support_left_line", "support_right_line") if g not in groups]
    if missing:
        return "the implicit reference models three-point bending (velocity loads on the groups load_line, " \
               f"support_left_line, support_right_line); this scene has none on {', '.join(missing)}"
    return None


def _plane_strain(doc: dict) -> bool:
    """Front and back faces held in z (plane strain) rather than free (plane stress)."""
    held = set()
    for ld in doc.get("loads", []):
        sel = ld.get("nodes") or {}
        if ld.get("kind") == "velocity" and sel.get("group") in ("front", "back") and "z" in ld.get("components", []):
            held.add(sel["group"])
    return held == {"front", "back"}


def _hinge_share(mesh, depth: float) -> float:
    """Share of the ligament's lumped (node-pair) area on the top line y = depth, under the load:
    in three-point bending that is the compressive hinge about which the two halves rotate, so
    its node pairs never open and the ligament cannot separate completely; the rest of the
    ligament can, and then dissipates G_F x (1 - share) x ligament area."""
    tris = mesh.groups["ligament"].entities
    p = mesh.points[tris]
    a = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    top = np.abs(p[:, :, 1] - depth) < 1e-9 * max(depth, 1.0)
    return float((a[:, None] / 3.0 * top).sum() / a.sum())


def _beam_crack(data, geom) -> dict:
    """Where the crack started and how far it ran, from the failure log (:func:`failure_log`):
    the deleted bonds of a particle run; the inserted faces of an adaptive run (there the crack
    is the cohesive crack, its tip where the faces reach their strength, the process zone
    included)."""
    d = failure_log(data)
    a = geom["notch_depth"]
    if not d or len(d.get("time", [])) == 0:
        return {"crack_started_at": None, "crack_on_ligament_fraction": math.nan, "crack_length_final_m": 0.0}
    order = np.argsort(d["time"], kind="stable")
    x, y, tt = d["x"][order], d["y"][order], d["time"][order]
    width = max(geom.get("band_width") or 0.04, 1e-9)
    first = (float(x[0]), float(y[0]))
    near = np.abs(x) <= 0.5 * width
    tip = np.maximum.accumulate(np.where(near, y, a))
    return {
        "crack_started_at": first, "crack_start_time_s": float(tt[0]),
        "crack_start_distance_to_notch_tip_m": float(math.hypot(first[0], first[1] - a)),
        "crack_on_ligament_fraction": float(np.mean(np.abs(x) < 1e-6)),
        "crack_in_band_fraction": float(np.mean(near)),
        "crack_max_offset_m": float(np.max(np.abs(x))),
        "crack_length_final_m": float(tip[-1] - a),
        "crack_length_over_ligament": float((tip[-1] - a) / (geom["depth"] - a)),
        "crack_history": {"time": tt.tolist(), "length": (tip - a).tolist()},
    }


def _process_zone(data, system, law, G_c: float, geom) -> dict:
    """Damage up the ligament at the last checkpoint: dissipated / G_c of the bonds on the
    ligament plane (1 = separated) against height, where the most damaged ligament bond is,
    how far up softening has started (> 1 % of G_c) and the share of the energy the
    ligament bonds dissipated."""
    ck = _checkpoint_state(data["dir"])
    if ck is None:
        return {}
    names = [s.name for s in law.state]
    b = system.assembly.bonds
    X = system.reference
    c = X[:, b.nodes[:, 0, :]].mean(axis=2)
    area = b.area
    st = ck["law_state"]
    if "dissipated" in names:
        w = st[names.index("dissipated")]  # (3, nb) J/m^2 at the three points
        frac = np.clip(w.mean(axis=0) / G_c, 0.0, 1.0)
        energy = (w * (area / 3.0)[None, :]).sum(axis=0)
    elif law.damage_state:
        frac = st[names.index(law.damage_state)].mean(axis=0)
        energy = np.zeros(b.n)
    else:
        return {}
    deleted = data["deletions"].get("bond", np.zeros(0, np.int64)).astype(np.int64)
    frac[deleted] = 1.0
    if deleted.size:
        energy[deleted] = data["deletions"]["dissipated"]
    lig = np.abs(c[0]) < 1e-6 * max(geom["span"], 1.0)
    a = geom["notch_depth"]
    yl, fl = c[1, lig], frac[lig]
    order = np.argsort(yl)
    yl, fl = yl[order], fl[order]
    return _ligament_profile(ck["time"], yl, fl, a, float(energy[lig].sum()), float(energy.sum()))


def _ligament_profile(time_s, yl, fl, a, on_ligament: float, total: float) -> dict:
    """The process-zone keys from the ligament's bonds or faces: heights ``yl`` (ascending) and
    their dissipated fraction of G_c ``fl``, the notch depth ``a``, the energy dissipated on the
    ligament and in all (J)."""
    soft = yl[fl > 0.01]
    return {
        "process_zone_time_s": time_s,
        "ligament_profile": {"y": yl.tolist(), "dissipated_fraction": fl.tolist()},
        "most_damaged_ligament_bond_height_m": float(yl[np.argmax(fl)] - a) if yl.size else math.nan,
        "softening_front_m": float(soft.max() - a) if soft.size else 0.0,
        "ligament_energy_share": on_ligament / total if total > 0 else math.nan,
        "damage_decreases_up_the_ligament": bool(np.all(np.diff(
            np.maximum.accumulate(fl[::-1])[::-1]) <= 1e-12)) if fl.size else False,
    }


def cohesive_reference_cached(run_dir, law: dict, geom: dict, material: dict, plane_strain: bool,
                              ref_mesh: dict, d_max: float) -> dict:
    """:func:`cohesive_reference` for the run's material, crack-path law and beam geometry,
    cached in the run folder (``cohesive_reference.npz``)."""
    path = Path(run_dir) / "cohesive_reference.npz"
    softening = softening_of(law["law"])
    g = {k: float(geom.get(k) or 0.0) for k in ("span", "depth", "thickness", "notch_depth", "notch_width",
                                                  "overhang", "band_width")}
    key = json.dumps([law["G_c"], law["strength"], softening, material["young_modulus"], material["poisson_ratio"],
                      g, bool(plane_strain), ref_mesh, d_max])
    if path.exists():
        z = np.load(path, allow_pickle=False)
        if str(z["key"]) == key:
            return {"deflection": z["deflection"], "P": z["P"], "softening": softening,
                    "mesh": json.loads(str(z["mesh"])), "geometry": json.loads(str(z["geometry"]))}
    band_width = ref_mesh.get("band_width", REFERENCE_MESH["band_width"] * g["depth"] / 0.2)
    ref = cohesive_reference(E=material["young_modulus"], nu=material["poisson_ratio"], f_t=law["strength"],
                             G_F=law["G_c"], softening=softening, span=g["span"], depth=g["depth"],
                             thickness=g["thickness"], notch_depth=g["notch_depth"], notch_width=g["notch_width"],
                             overhang=g["overhang"], element_size=ref_mesh["element_size"],
                             band_size=ref_mesh["band_size"], band_width=band_width, d_max=d_max,
                             plane_strain=plane_strain)
    np.savez(path, deflection=ref["deflection"], P=ref["P"], key=key, mesh=json.dumps(ref["mesh"]),
             geometry=json.dumps(ref["geometry"]))
    return ref


def notched_beam_analysis(data, model=None, with_reference: bool = True, reference_mesh_sizes: dict | None = None):
    """(errors dict, series, system) of a notched-beam run (particle or adaptive mode: see the
    module docstring for the keys an adaptive run has instead of the bonds'; its ``series`` then
    holds ``faces``, :func:`face_state`)."""
    doc = data["scenario"]
    geom = generator_geometry(doc["mesh"])
    mat = doc["material"]
    P, dfl = _load_and_gauge(data, "load", "deflection", "notched-beam")
    cmod = gauge(data, "cmod") if "cmod" in data["gauge_names"] else None
    t = data["time"]
    ip = int(np.argmax(P))
    if model is None:
        _, model = _rebuild(data)
    system = model.system
    adaptive = is_adaptive(data)
    if adaptive:
        faces = face_state(data, system)
        law = crack_path_law_faces(system, model.mesh, "ligament", faces)
    else:
        law = crack_path_law(system, model.mesh, "ligament")
    lig_area = (geom["depth"] - geom["notch_depth"]) * geom["thickness"]
    published = published_reference(geom, float(mat["young_modulus"]), float(mat["poisson_ratio"]))
    out = {
        "kind": "notched_beam", "mode": data["mode"],
        "crack_log": "insertion log" if adaptive else "deletion log",
        "geometry": {k: geom[k] for k in ("span", "depth", "thickness", "notch_depth", "notch_width", "overhang")},
        "law": law["law"], "G_F": law["G_c"], "f_t": law["strength"], "crack_path": law["crack_path"],
        "peak_load_N": float(P[ip]), "deflection_at_peak_m": float(dfl[ip]), "time_at_peak_s": float(t[ip]),
        "published_reference": published,
        "final_deflection_m": float(dfl[-1]),
        **_common(data, ip),
        "damping_work_over_external_at_peak": float(data["damping"][ip] / data["external_work"][ip])
        if data["external_work"][ip] else math.nan,
        "G_F_x_ligament_J": law["G_c"] * lig_area,
        "dissipated_over_GF_ligament": float(data["dissipated"][-1] / (law["G_c"] * lig_area)),
    }
    if published["available"]:
        errs = petersson_errors(dfl, P, thickness=geom["thickness"])
        U = np.maximum(internal_energy(data), 1e-300)
        out.update({
            "reference_points": errs,
            "load_error_0365": errs[0]["relative_error"], "load_error_0607": errs[1]["relative_error"],
            "kinetic_ratio_at_points": [float(np.interp(e["deflection"], dfl, data["kinetic"] / U))
                                        if dfl[-1] >= e["deflection"] else math.nan for e in errs],
            "floor": {"tolerance": PETERSSON_TOLERANCE,
                      "met": bool(all(abs(e["relative_error"]) <= PETERSSON_TOLERANCE for e in errs))},
        })
    else:
        out["reference_points"] = []
    if cmod is not None:
        out["cmod_at_peak_m"] = float(cmod[ip])
        out["final_cmod_m"] = float(cmod[-1])
    hinge = _hinge_share(model.mesh, geom["depth"])
    out["ligament_hinge_share"] = hinge
    out["dissipated_over_GF_ligament_off_hinge"] = float(
        data["dissipated"][-1] / (law["G_c"] * lig_area * (1.0 - hinge)))
    out.update(_beam_crack(data, geom))
    if adaptive:
        out.update(_face_energy(data, system, faces, law["G_c"]))
        out.update(_face_process_zone(system, faces, law["G_c"], geom,
                                      face_path_mask(system, model.mesh, "ligament")))
    else:
        out.update(_deleted_bond_energy(data, system, law["G_c"]))
        out.update(_process_zone(data, system, system.law, law["G_c"], geom))
    series = {"time": t, "P": P, "deflection": dfl, "cmod": cmod}
    if adaptive:
        series["faces"] = faces
    if with_reference:
        why_not = _three_point_bending(doc)
        if why_not:
            out["cohesive_reference"] = {"available": False, "reason": why_not}
        else:
            try:
                out.update(_against_cohesive_reference(data, law, geom, mat, dfl, P, ip, published,
                                                       reference_mesh_sizes, series))
            except Exception as exc:  # the report must not fail because of the side computation
                out["cohesive_reference"] = {"available": False, "reason": f"failed: {exc!r}"}
    return out, series, system


def _against_cohesive_reference(data, law, geom, mat, dfl, P, ip, published, sizes, series) -> dict:
    sizes = dict(sizes) if sizes else reference_mesh(geom["depth"], REFERENCE_MESH)
    d_max = max(1.0e-3, 1.05 * 0.607e-3) if published["available"] else 1.05 * max(float(dfl.max()), 1e-9)
    ref = cohesive_reference_cached(data["dir"], law, geom, mat, _plane_strain(data["scenario"]), sizes, d_max)
    series["reference"] = ref
    i_ref = int(np.argmax(ref["P"]))
    d_peak = float(ref["deflection"][i_ref])
    info = {"available": True, "peak_load_N": float(ref["P"][i_ref]), "deflection_at_peak_m": d_peak,
            "mesh": ref["mesh"], "softening": ref["softening"], "geometry": ref["geometry"],
            "law_parameters": {"f_t": law["strength"], "G_F": law["G_c"]}}
    out = {"cohesive_reference": info, "run_vs_cohesive_reference_peak": float(P[ip] / ref["P"][i_ref] - 1.0)}
    # the curve at fixed fractions of the reference's peak deflection: any beam
    at = []
    for f in (0.5, 1.0, 1.5, 2.0):
        d_at = f * d_peak
        r = interpolate_curve(ref["deflection"], ref["P"], d_at)
        if not math.isfinite(r):  # beyond the reference's range (the run's largest deflection)
            continue
        m = interpolate_curve(dfl, P, d_at)
        at.append({"deflection_m": d_at, "reference_N": r, "measured_N": m,
                   "relative_error": float(m / r - 1.0) if r and math.isfinite(m) and math.isfinite(r) else math.nan})
    out["run_vs_cohesive_reference_at"] = at
    if published["available"]:  # at the published points' deflections too
        for key, d_at in (("0365", 0.365e-3), ("0607", 0.607e-3)):
            r = interpolate_curve(ref["deflection"], ref["P"], d_at)
            m = interpolate_curve(dfl, P, d_at)
            info[f"load_{key}"] = r
            out[f"run_vs_cohesive_reference_{key}"] = float(m / r - 1.0) if r and math.isfinite(m) else math.nan
    return out


# ============================================================================ DCB
def _smoothed_peak(x, P, ref, window: float = 0.1e-3) -> dict:
    """Peak of the load averaged over a ``window`` of opening (m): the raw maximum of an explicit
    run includes the first dynamic overshoot of the crack start."""
    if x.size < 3 or x.max() <= window:
        return {}
    grid = np.linspace(0.0, x.max(), 2000)
    order = np.argsort(x, kind="stable")
    Pg = np.interp(grid, x[order], P[order])
    n = max(int(round(window / (grid[1] - grid[0]))), 1)
    Ps = np.convolve(Pg, np.ones(n) / n, mode="same")
    k = int(np.argmax(Ps[n:-n])) + n if Ps.size > 2 * n else int(np.argmax(Ps))
    return {"peak_load_smoothed_N": float(Ps[k]), "opening_at_smoothed_peak_m": float(grid[k]),
            "peak_error_smoothed": float(Ps[k] / ref - 1.0), "smoothing_window_m": window}


def dcb_analysis(data, model=None):
    """(errors dict, series, system) of a DCB run (particle or adaptive mode, as
    :func:`notched_beam_analysis`)."""
    doc = data["scenario"]
    geom = generator_geometry(doc["mesh"])
    E = float(doc["material"]["young_modulus"])
    nu = float(doc["material"]["poisson_ratio"])
    plane_strain = _plane_strain(doc)
    Ep = E / (1 - nu**2) if plane_strain else E
    B, h, a0, L = geom["width"], geom["arm_thickness"], geom["crack_length"], geom["length"]
    P, op = _load_and_gauge(data, "load_top", "opening", "DCB")
    if model is None:
        _, model = _rebuild(data)
    system = model.system
    adaptive = is_adaptive(data)
    if adaptive:
        faces = face_state(data, system)
        law = crack_path_law_faces(system, model.mesh, "interface", faces)
    else:
        law = crack_path_law(system, model.mesh, "interface")
    G = law["G_c"]
    t = data["time"]
    ip = int(np.argmax(P))
    Pc = dcb_initiation_load(a0, Ep, B, h, G)
    Pc_simple = dcb_initiation_load(a0, Ep, B, h, G, chi=0.0)
    out = {
        "kind": "dcb", "mode": data["mode"], "crack_log": "insertion log" if adaptive else "deletion log",
        "law": law["law"], "G_c": G, "strength": law["strength"], "crack_path": law["crack_path"],
        "geometry": {"length": L, "arm_thickness": h, "width": B, "crack_length": a0},
        "E_beam_theory": Ep, "plane_strain": plane_strain,
        "peak_load_N": float(P[ip]), "opening_at_peak_m": float(op[ip]),
        "cbt_peak_load_N": Pc, "simple_beam_peak_load_N": Pc_simple, "chi": CHI_KANNINEN,
        "peak_error": float(P[ip] / Pc - 1.0),
        **_smoothed_peak(op, P, Pc),
        **_common(data, ip),
        "G_c_x_interface_J": G * B * (L - a0),
        "dissipated_over_Gc_interface": float(data["dissipated"][-1] / (G * B * (L - a0))),
    }
    # crack front from the failure log: largest x of the deleted interface bonds (particles) / of
    # the inserted interface faces (adaptive: the cohesive crack's tip, process zone included) so far
    d = failure_log(data)
    front, order, on = crack_front(d, t, a0, h, L)
    if order.size:
        out["inserted_interface_fraction" if adaptive else "deleted_interface_fraction"] = float(on.mean())
        out["crack_started_at"] = (float(d["x"][order][0]), float(d["y"][order][0]))
    out["crack_length_final_m"] = float(front[-1])
    # propagation branch: after the peak, crack front between a0 + 2 elements and L - 2.5 h
    es = geom.get("element_size") or h / 3.0
    post = np.arange(t.size) > ip
    branch = post & (front >= a0 + 2 * es) & (front <= L - 2.5 * h) & (P > 0) & (op > 0)
    out["propagation_points"] = int(branch.sum())
    if branch.sum() >= 5:
        n_fit = fit_power_law(op[branch], P[branch])
        ref = dcb_load_displacement(op[branch], a0, Ep, B, h, G)
        out.update({
            "propagation_exponent": n_fit,
            "propagation_exponent_error": float(abs(n_fit + 0.5) / 0.5),
            "propagation_load_error_mean": float(np.mean(np.abs(P[branch] / ref - 1.0))),
            "propagation_load_error_max": float(np.max(np.abs(P[branch] / ref - 1.0))),
            "propagation_opening_range_m": [float(op[branch].min()), float(op[branch].max())],
            "crack_length_vs_beam_theory_mean_m": float(np.mean(np.abs(
                front[branch] - dcb_crack_length(P[branch], Ep, B, h, G)))),
        })
    out["floor"] = {"peak_tolerance": DCB_PEAK_TOLERANCE, "exponent_tolerance": DCB_EXPONENT_TOLERANCE,
                    "met": bool(abs(out["peak_error"]) <= DCB_PEAK_TOLERANCE
                                and out.get("propagation_exponent_error", math.inf) <= DCB_EXPONENT_TOLERANCE)}
    series = {"time": t, "P": P, "opening": op, "front": front, "branch": branch}
    if adaptive:
        out.update(_face_energy(data, system, faces, G))
        on_path = face_path_mask(system, model.mesh, "interface")
        if faces is not None and faces["damage"] is not None:
            sep = on_path & (faces["damage"] >= 1.0).all(axis=0)
            out["separated_crack_length_final_m"] = float(max(a0, system.face_centroid[sep, 0].max())) \
                if sep.any() else a0
        series["faces"] = faces
    else:
        out.update(_deleted_bond_energy(data, system, G))
    return out, series, system


# ============================================================================ report entry
def report(run_dir, render: bool = True, with_reference: bool = True, merge_summary: bool = True,
           reference_mesh: dict | None = None, figures: bool = True, model=None, summary: dict | None = None) -> dict:
    """Analyse a finished notched-beam or DCB run folder: errors, fracture_report.json, a
    ``fracture`` block in its summary.json (``merge_summary``) and (``figures``) the figures.
    ``model``: the run's model (mesh + system) if at hand, else it is rebuilt from the stored
    scenario; ``summary``: the run's summary dict if at hand. Returns the errors dict."""
    t0 = time.perf_counter()
    data = read_run(run_dir, summary)
    gen = data["scenario"]["mesh"]["generator"]
    run_dir = Path(run_dir)
    if gen not in FRACTURE_GENERATORS:
        raise ValueError(f"{run_dir}: not a fracture scenario (mesh generator {gen!r}; the report knows "
                         f"{', '.join(FRACTURE_GENERATORS)})")
    if gen == "notched_beam":
        res, series, system = notched_beam_analysis(data, model=model, with_reference=with_reference,
                                                    reference_mesh_sizes=reference_mesh)
    else:
        res, series, system = dcb_analysis(data, model=model)
    figs = []
    if figures:
        from gdem_fracture.report import fracture_plots as fp

        if gen == "notched_beam":
            figs = fp.plot_notched_beam(run_dir, res, series)
            window = ((-0.125 * res["geometry"]["span"], -1.0, -1.0), (0.125 * res["geometry"]["span"], 1.0, 1.0))
        else:
            figs = fp.plot_dcb(run_dir, res, series)
            window = None
        figs.append(fp.plot_energies(run_dir, data))
        if render:
            G = res.get("G_F", res.get("G_c"))
            scale = 100.0 if gen == "notched_beam" else 5.0
            try:
                if is_adaptive(data):
                    res["render"] = fp.render_adaptive_damage_png(data, system, series.get("faces"), G,
                                                                  run_dir / "damage.png", window=window, scale=scale)
                else:
                    res["render"] = fp.render_damage_png(data, system, system.law, G, run_dir / "damage.png",
                                                         window=window, scale=scale)
                figs.append(run_dir / "damage.png")
            except Exception as exc:  # no display / VTK problems must not lose the numbers
                res["render_error"] = repr(exc)
            if is_adaptive(data):
                try:
                    group = FRACTURE_GENERATORS[gen][1]
                    on = face_path_mask(system, system.mesh, group)
                    res.setdefault("render", {}).update(fp.render_crack_faces_png(
                        system, series.get("faces"), on, run_dir / "crack_faces.png",
                        camera="zy" if gen == "notched_beam" else "xz"))
                    figs.append(run_dir / "crack_faces.png")
                except Exception as exc:
                    res["render_crack_faces_error"] = repr(exc)
    res["figures"] = [str(Path(p).name) for p in figs]
    res["report_time_s"] = time.perf_counter() - t0
    (run_dir / REPORT_NAME).write_text(json.dumps(jsonable(res), indent=2) + "\n")
    if merge_summary:
        summ = json.loads((run_dir / "summary.json").read_text())
        before = summ.get("fracture") or {}
        summ["fracture"] = fracture_block(res)
        if "crack_analytics" in before:  # gdem_fracture.analysis.cracks' sub-block: kept
            summ["fracture"]["crack_analytics"] = before["crack_analytics"]
        (run_dir / "summary.json").write_text(json.dumps(jsonable(summ), indent=2) + "\n")
    return res


def fracture_block(res: dict) -> dict:
    """The ``fracture`` block of summary.json: the report without its long series."""
    return jsonable({k: v for k, v in res.items() if k not in ("crack_history", "ligament_profile")})


def fracture_summary(out, scenario, summary: dict, model=None, log=print) -> dict:
    """End-of-run hook of ``gdem run``, called once results.h5 is closed and before summary.json
    is written: for a notched-beam or DCB scene in particle mode or in adaptive mode, the fracture
    report of the run folder ``out`` (fracture_report.json; the figures with ``[output] plots =
    true``); returns ``summary`` with its ``fracture`` block (the caller writes summary.json).
    Other scenes (another mesh generator, continuum mode, bonds or a law that cannot fail) and
    runs that recorded nothing: ``summary`` unchanged. Never raises: a failed report is recorded
    as ``fracture.error``."""
    try:
        if not _reportable(scenario, summary, model):
            return summary
    except Exception:  # a scenario object without what is asked: not a fracture run
        return summary
    try:
        res = report(out, render=scenario.output.plots, figures=scenario.output.plots, model=model,
                     summary=summary, merge_summary=False)
    except Exception as exc:
        log(f"gdem: warning: the fracture report failed ({type(exc).__name__}: {exc})")
        return dict(summary, fracture={"error": f"{type(exc).__name__}: {exc}"})
    summary = dict(summary, fracture=fracture_block(res))
    for line in describe(res):
        log(f"  {line}")
    return summary


def _reportable(scenario, summary: dict, model=None) -> bool:
    """Does :func:`fracture_summary` report this run? A notched-beam / DCB scene that recorded
    energies, in particle mode with a failure criterion, or in adaptive mode with a law that can
    crack (extrinsic, or intrinsic on bonded faces: not a law that never fails)."""
    if scenario.mesh.generator not in FRACTURE_GENERATORS or not summary.get("energy_ledger_J"):
        return False
    if scenario.model.kind == "particles":
        return scenario.failure.criterion is not None
    if scenario.model.kind == "adaptive":
        system = getattr(model, "system", None)
        return summary.get("adaptive") is not None and not getattr(system, "never_fails", False)
    return False


def describe(res: dict) -> list[str]:
    """Two lines of the report for the run's log (three for an adaptive run: the cohesive faces)."""
    lines = _describe_loads(res)
    if res.get("mode") == "adaptive":
        ratio = res.get("separated_energy_ratio")
        sep = (f"the separated node pairs dissipated {ratio:.4f} x G_c x their area"
               if ratio is not None and math.isfinite(ratio) else "no node pair separated")
        bonded = f" ({res['n_bonded']} bonded from the start)" if res.get("n_bonded") else ""
        lines.append(f"fracture: {res.get('n_inserted', 0)} faces inserted{bonded}, "
                     f"{res.get('n_separated_faces', 0)} separated; {sep}")
    return lines


def _describe_loads(res: dict) -> list[str]:
    if res["kind"] == "notched_beam":
        pub = res["published_reference"]
        if pub["available"]:
            first = (f"fracture: load at 0.365 mm {_pct(res['load_error_0365'])}, at 0.607 mm "
                     f"{_pct(res['load_error_0607'])} of Petersson's points (floor 5 %: "
                     f"{'met' if res['floor']['met'] else 'NOT met'})")
        else:
            first = f"fracture: {pub['reason']}"
        ref = res.get("cohesive_reference") or {}
        second = (f"fracture: peak {res['peak_load_N']:.4g} N, {_pct(res['run_vs_cohesive_reference_peak'])} of the "
                  f"implicit same-law reference ({ref['peak_load_N']:.4g} N)" if ref.get("available")
                  else f"fracture: peak {res['peak_load_N']:.4g} N; implicit reference: {ref.get('reason', 'not computed')}")
        return [first, second]
    return [f"fracture: peak {res['peak_load_N']:.4g} N, {_pct(res['peak_error'])} of corrected beam theory "
            f"({res['cbt_peak_load_N']:.4g} N); propagation exponent "
            f"{res.get('propagation_exponent', math.nan):.3f} (-0.5)"]


def _pct(x) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{x:+.1%}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gdem_fracture.report.fracture",
                                 description="Fracture report of finished notched-beam / DCB run folders.")
    ap.add_argument("runs", nargs="+", help="finished run folders")
    ap.add_argument("--no-render", action="store_true", help="no 3-D damage render")
    ap.add_argument("--no-figures", action="store_true", help="numbers only")
    args = ap.parse_args(argv)
    for r in args.runs:
        res = report(r, render=not args.no_render, figures=not args.no_figures)
        print(json.dumps(fracture_block(res), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
