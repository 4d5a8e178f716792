"""Post-processing of the fracture scenarios: Petersson's notched beam and the mode-I DCB.

For a finished run folder (``gdem run scenarios/petersson_beam.toml`` or
``scenarios/dcb_mode1.toml``) :func:`report` reads ``summary.json`` and ``results.h5`` and
writes, into the run folder,

* ``load_deflection.png`` (Petersson: load vs mid-span deflection with the reference points and
  their 5 % bands; DCB: load vs opening with corrected beam theory), ``load_cmod.png``
  (Petersson), ``dcb_loglog.png`` (DCB propagation branch and its power-law fit),
  ``crack_length.png`` (crack length over time from the deletion log), ``energies.png``;
* ``damage.png``: a 3-D off-screen render of the cracked body coloured by bond damage
  (:mod:`gdem_fracture.output.render`) from the run's last checkpoint;
* ``fracture_report.json`` and a ``fracture`` entry merged into ``summary.json``: the errors
  against the references, the energy checks, the kinetic/internal energy ratio before the peak,
  the added mass and the damping work, the wall time.

Petersson errors use the reference points of code_aster's ssnp166 (``reference.fracture``); the
run is also compared with :func:`cohesive_reference`, an independent quasi-static computation of
the *same* cohesive-crack model (continuum linear tets, cohesive springs on the ligament only,
implicit), which separates what the traction-separation law gives from what the explicit
particle engine adds.

Command line::

    python -m gdem_fracture.fracture_report RUN_DIR [RUN_DIR ...]   # report on finished runs
    python -m gdem_fracture.fracture_report --benchmarks              # error vs run time study

``--benchmarks`` runs the Petersson beam at 2-3 mesh sizes x loading times, the DCB at two mesh
sizes and the three laws at equal fracture energy, each as a ``gdem run`` subprocess (one numba
thread, wall and CPU time recorded), then writes ``docs/fracture-benchmarks.md`` and its figures
in ``docs/figures/fracture/``.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np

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

ROOT = Path(__file__).resolve().parents[1]
REPORT_NAME = "fracture_report.json"


# ============================================================================ reading a run
def read_run(run_dir) -> dict:
    """Everything the reports need from a run folder (SI units)."""
    run_dir = Path(run_dir)
    summary = json.loads((run_dir / "summary.json").read_text())
    data = {"dir": run_dir, "summary": summary}
    with h5py.File(run_dir / "results.h5", "r", locking=False) as f:
        data["scenario"] = json.loads(f["scenario"][()].decode() if isinstance(f["scenario"][()], bytes)
                                      else f["scenario"][()])
        s = f["series"]
        for k in ("time", "kinetic", "tet_strain", "bond", "dissipated", "released", "contact", "damping",
                  "external_work", "balance_residual"):
            data[k] = s[k][...] if k in s else np.zeros_like(s["time"][...])
        data["reactions"] = s["reactions"][...]
        data["reaction_names"] = [str(n) for n in s["reactions"].attrs.get("names", [])]
        data["gauges"] = s["gauges"][...]
        data["gauge_names"] = [str(n) for n in s["gauges"].attrs.get("names", [])]
        dele = {}
        if "deletions" in f:
            for k in f["deletions"]:
                dele[k] = f["deletions"][k][...]
        data["deletions"] = dele
    return data


def _load_named(data, name_prefix: str) -> int:
    for i, n in enumerate(data["reaction_names"]):
        if n == name_prefix:
            return i
    raise KeyError(f"no velocity load named {name_prefix!r} in {data['reaction_names']}")


def load_curve(data, load_name: str) -> np.ndarray:
    """Force (N) the named velocity-load set applies to the body, along its load direction."""
    doc_loads = [ld for ld in data["scenario"].get("loads", []) if ld.get("name") == load_name]
    d = np.asarray(doc_loads[0]["direction"], float) if doc_loads else np.array([0.0, 1.0, 0.0])
    d = d / np.linalg.norm(d)
    return data["reactions"][:, _load_named(data, load_name), :] @ d


def gauge(data, name: str) -> np.ndarray:
    return data["gauges"][:, data["gauge_names"].index(name)]


def internal_energy(data) -> np.ndarray:
    return data["tet_strain"] + data["bond"] + data["contact"]


def kinetic_ratio(data, until: int | None = None, threshold: float = 0.01) -> float:
    """max kinetic / internal energy over the records with internal energy above ``threshold`` x
    its maximum (the engine's ``kinetic_ratio_max`` convention), up to record ``until``."""
    U = internal_energy(data)
    k = data["kinetic"]
    n = len(U) if until is None else until + 1
    on = np.flatnonzero(U[:n] > threshold * U.max())
    return float(np.max(k[on] / U[on])) if on.size else math.nan


# ============================================================================ law helpers
def _law(data):
    import constitutive

    law_name = data["scenario"]["bond"]["law"]
    if law_name.startswith("file:"):
        src = data["scenario"].get("_source_dir") or str(ROOT / "scenarios")
        return constitutive.load_user_law(law_name[5:], src)
    return constitutive.get_law(law_name)


def _law_parameters(data, run_system=None) -> dict:
    from gdem_fracture.scenario import parse_scenario

    sc = parse_scenario(data["scenario"], ROOT / "scenarios")
    law = _law(data)
    return dict(law.parameter_values(sc.bond.parameters))


def law_mode_one(data) -> dict:
    """Mode-I fracture energy (J/m^2) and strength (Pa) of the scenario's bond law."""
    law = _law(data)
    p = _law_parameters(data)
    G = float(law.fracture_energy(p, 1.0, 0.0, 0.0))
    for key in ("strength_normal", "sigma_c", "sigma_max", "strength"):
        if key in p:
            return {"law": law.name, "G_c": G, "strength": float(p[key]), "parameters": p}
    return {"law": law.name, "G_c": G, "strength": math.nan, "parameters": p}


# ============================================================================ crack from the log
def _build_system(data):
    """The run's particle system rebuilt from its scenario (deterministic mesh)."""
    from gdem_fracture.model_builder import build_model
    from gdem_fracture.scenario import parse_scenario

    sc = parse_scenario(data["scenario"], ROOT / "scenarios")
    return sc, build_model(sc)


def _checkpoint_state(run_dir):
    path = Path(run_dir) / "checkpoint.h5"
    if not path.exists():
        return None
    with h5py.File(path, "r", locking=False) as f:
        return {"time": float(f.attrs["time"]), "u": f["state/u"][...],
                "law_state": f["history/law_state"][...], "active": f["history/active"][...]}


def _last_snapshot(run_dir):
    """(time, displacement (n, 3)) of the last field snapshot, or None."""
    files = sorted((Path(run_dir) / "fields").glob("*.h5"))
    if not files:
        return None
    with h5py.File(files[-1], "r", locking=False) as f:
        return float(f.attrs["time"]), f["displacement"][...]


def render_damage_png(data, system, law, G_c: float, path_png, camera="xy", window=None, title="",
                      scale: float = 200.0) -> dict:
    """3-D render of the body near the crack, coloured per tet by the largest damage of its bonds
    (energy-based: dissipated / G_c where the law keeps the dissipated energy, else its damage
    variable; deleted bonds count 1), broken faces in gold, displacements magnified."""
    from gdem_fracture.output.render import render_damage

    ck = _checkpoint_state(data["dir"])
    b = system.assembly.bonds
    nb = b.n
    dmg = np.zeros(nb)
    if ck is not None:
        names = [s.name for s in law.state]
        st = ck["law_state"]
        if "dissipated" in names and G_c > 0:
            dmg = np.clip(st[names.index("dissipated")].max(axis=0) / G_c, 0.0, 1.0)
        elif law.damage_state:
            dmg = st[names.index(law.damage_state)].max(axis=0)
        u = ck["u"].T
        t_state = ck["time"]
    else:
        u = None
        t_state = float(data["time"][-1])
    snap = _last_snapshot(data["dir"])
    t_damage = t_state if ck is not None else None
    if snap is not None and (u is None or snap[0] >= t_state):
        t_state, u = snap
    deleted = data["deletions"].get("bond", np.zeros(0, np.int64)).astype(np.int64)
    dmg[deleted] = 1.0
    unb = ~system.active.astype(bool) if ck is None else None
    T = system.n_tets
    tet_d = np.zeros(T)
    np.maximum.at(tet_d, b.tets[:, 0], dmg)
    np.maximum.at(tet_d, b.tets[:, 1], dmg)
    pts = system.reference.T
    cells = system.cells
    keep = np.arange(T)
    if window is not None:
        c = pts[cells].mean(axis=1)
        lo, hi = np.asarray(window[0]), np.asarray(window[1])
        keep = np.flatnonzero(np.all((c >= lo) & (c <= hi), axis=1))
    broken = None
    if deleted.size:
        faces = np.concatenate([b.nodes[deleted, 0, :], b.nodes[deleted, 1, :]])
        inwin = np.isin(b.tets[deleted, 0], keep) | np.isin(b.tets[deleted, 1], keep)
        faces = faces[np.concatenate([inwin, inwin])]
        broken = faces
    sub_cells = cells[keep]
    render_damage(path_png, pts, sub_cells, u, tet_d[keep], scale=scale,
                  title=title or f"bond damage at t = {t_state * 1e3:.1f} ms", camera=camera,
                  broken_faces=broken, scalar_title="damage")
    del unb
    return {"render_time_s": t_state, "render_damage_time_s": t_damage,
            "render_from": "checkpoint" if ck is not None else "deletion log",
            "bonds_damaged_over_half": int(np.count_nonzero(dmg > 0.5))}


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


# ============================================================================ Petersson
def petersson_analysis(data, with_reference: bool = True, reference_mesh: dict | None = None) -> dict:
    sc_doc = data["scenario"]
    mesh = {**dict(span=2.0, depth=0.2, thickness=0.05, notch_depth=0.1, band_width=0.04),
            **{k: v for k, v in sc_doc["mesh"].items() if k != "generator"}}
    P = load_curve(data, "load")
    dfl = gauge(data, "deflection")
    cmod = gauge(data, "cmod") if "cmod" in data["gauge_names"] else None
    t = data["time"]
    ip = int(np.argmax(P))
    errs = petersson_errors(dfl, P, thickness=mesh["thickness"])
    law = law_mode_one(data)
    lig_area = (mesh["depth"] - mesh["notch_depth"]) * mesh["thickness"]
    s = data["summary"]
    ext = float(data["external_work"][-1])
    out = {
        "kind": "petersson",
        "law": law["law"], "G_F": law["G_c"], "f_t": law["strength"],
        "peak_load_N": float(P[ip]), "deflection_at_peak_m": float(dfl[ip]), "time_at_peak_s": float(t[ip]),
        "reference_points": errs,
        "load_error_0365": errs[0]["relative_error"], "load_error_0607": errs[1]["relative_error"],
        "final_deflection_m": float(dfl[-1]),
        "kinetic_ratio_prepeak": kinetic_ratio(data, ip),
        "kinetic_ratio_at_points": [float(np.interp(e["deflection"], dfl, data["kinetic"] / np.maximum(
            internal_energy(data), 1e-300))) if dfl[-1] >= e["deflection"] else math.nan for e in errs],
        "added_mass_fraction": (s.get("mass_scaling") or {}).get("added_fraction", 0.0),
        "damping_alpha": s.get("damping_alpha", 0.0),
        "damping_work_J": float(data["damping"][-1]),
        "damping_work_over_external": float(data["damping"][-1] / ext) if ext else math.nan,
        "damping_work_over_external_at_peak": float(data["damping"][ip] / data["external_work"][ip])
        if data["external_work"][ip] else math.nan,
        "energy_balance_error": s.get("energy_balance_error"),
        "dissipated_J": float(data["dissipated"][-1]),
        "G_F_x_ligament_J": law["G_c"] * lig_area,
        "dissipated_over_GF_ligament": float(data["dissipated"][-1] / (law["G_c"] * lig_area)),
        "wall_time_s": s.get("wall_time_s"), "n_steps": s.get("n_steps"), "n_tets": s.get("n_tets"),
        "dt": s.get("dt"), "loop_time_s": s.get("loop_time_s"),
    }
    if cmod is not None:
        out["cmod_at_peak_m"] = float(cmod[ip])
        out["final_cmod_m"] = float(cmod[-1])
    sc, model = _build_system(data)
    system = model.system
    hinge = _hinge_share(model.mesh, mesh["depth"])
    out["ligament_hinge_share"] = hinge
    out["dissipated_over_GF_ligament_off_hinge"] = float(
        data["dissipated"][-1] / (law["G_c"] * lig_area * (1.0 - hinge)))
    out.update(_deleted_bond_energy(data, system, law["G_c"]))
    out.update(_petersson_crack(data, mesh))
    out.update(_process_zone(data, system, _law(data), law["G_c"], mesh))
    series = {"time": t, "P": P, "deflection": dfl, "cmod": cmod}
    if with_reference:
        try:
            ref = cohesive_reference_cached(data["dir"], law, mesh, sc, reference_mesh or REFERENCE_MESH)
            series["reference"] = ref
            out["cohesive_reference"] = {
                "peak_load_N": float(ref["P"].max()),
                "deflection_at_peak_m": float(ref["deflection"][np.argmax(ref["P"])]),
                "mesh": ref["mesh"], "softening": ref["softening"],
                "load_0365": interpolate_curve(ref["deflection"], ref["P"], 0.365e-3),
                "load_0607": interpolate_curve(ref["deflection"], ref["P"], 0.607e-3),
            }
            for key, d_at in (("run_vs_cohesive_reference_0365", 0.365e-3), ("run_vs_cohesive_reference_0607", 0.607e-3)):
                r = interpolate_curve(ref["deflection"], ref["P"], d_at)
                m = interpolate_curve(dfl, P, d_at)
                out[key] = float(m / r - 1.0) if r and math.isfinite(m) else math.nan
            out["run_vs_cohesive_reference_peak"] = float(P[ip] / ref["P"].max() - 1.0)
        except Exception as exc:  # the report must not fail because of the side computation
            out["cohesive_reference_error"] = repr(exc)
    return out, series, system, sc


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


def _petersson_crack(data, mesh) -> dict:
    d = data["deletions"]
    a = mesh["notch_depth"]
    if not d or len(d.get("time", [])) == 0:
        return {"crack_started_at": None, "crack_on_ligament_fraction": math.nan, "crack_length_final_m": 0.0}
    order = np.argsort(d["time"], kind="stable")
    x, y, tt = d["x"][order], d["y"][order], d["time"][order]
    width = max(mesh.get("band_width", 0.04), 1e-9)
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
        "crack_length_over_ligament": float((tip[-1] - a) / (mesh["depth"] - a)),
        "crack_history": {"time": tt.tolist(), "length": (tip - a).tolist()},
    }


def _process_zone(data, system, law, G_c: float, mesh) -> dict:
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
    else:
        frac = st[names.index(law.damage_state)].mean(axis=0)
        energy = np.zeros(b.n)
    deleted = data["deletions"].get("bond", np.zeros(0, np.int64)).astype(np.int64)
    frac[deleted] = 1.0
    if deleted.size:
        energy[deleted] = data["deletions"]["dissipated"]
    lig = np.abs(c[0]) < 1e-6 * max(mesh["span"], 1.0)
    a = mesh["notch_depth"]
    yl, fl = c[1, lig], frac[lig]
    order = np.argsort(yl)
    yl, fl = yl[order], fl[order]
    soft = yl[fl > 0.01]
    tot = float(energy.sum())
    return {
        "process_zone_time_s": ck["time"],
        "ligament_profile": {"y": yl.tolist(), "dissipated_fraction": fl.tolist()},
        "most_damaged_ligament_bond_height_m": float(yl[np.argmax(fl)] - a) if yl.size else math.nan,
        "softening_front_m": float(soft.max() - a) if soft.size else 0.0,
        "ligament_energy_share": float(energy[lig].sum() / tot) if tot > 0 else math.nan,
        "damage_decreases_up_the_ligament": bool(np.all(np.diff(
            np.maximum.accumulate(fl[::-1])[::-1]) <= 1e-12)) if fl.size else False,
    }


# ------------------------------------------------------------------ cohesive reference
def cohesive_reference(E=30e9, nu=0.2, f_t=3.33e6, G_F=124.0, softening="linear", span=2.0, depth=0.2,
                       thickness=0.05, notch_depth=0.1, notch_width=0.005, element_size=0.02,
                       band_size=0.005, band_width=0.04, d_max=1.0e-3, n_steps=200,
                       penalty=None) -> dict:
    """Quasi-static load-deflection curve of the cohesive-crack notched beam, independent of the
    particle engine: half beam (symmetry at x = 0) of continuum linear tets, one layer through
    the thickness (the run's plane-stress slab), linear-elastic everywhere except cohesive springs
    on the ligament nodes (lumped areas, mode I), the body condensed onto the ligament dofs,
    displacement control at the load line, Newton with line search at each step.

    ``softening``: "linear" (the bilinear/linear-softening laws: f_t to 0 at 2 G_F / f_t),
    "exponential" (f_t exp(-f_t w / G_F) after the penalty branch) or "xu_needleman" (the
    engine's exponential law: e f_t (w / d_n) exp(-w / d_n), G_F = e f_t d_n, no penalty branch). ``penalty`` the elastic branch (N/m^3), default
    1000 E / band_size (rigid). Returns dict deflection (m), P (N), mesh, softening."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spl

    from gdem_fracture.kernels.tet_element import lame
    from gdem_fracture.linear_stiffness import element_stiffness
    from gdem_fracture.mesh.beams import build_notched_beam
    from gdem_fracture.particles import TetGeometry

    m = build_notched_beam(span=span, depth=depth, thickness=thickness, notch_depth=notch_depth,
                           notch_width=notch_width, element_size=element_size, band_size=band_size,
                           band_width=band_width, layers_through_thickness=1)
    P0, tets = m.points, m.tets
    right = tets[P0[tets].mean(axis=1)[:, 0] > 0]
    used = np.unique(right)
    idx = -np.ones(len(P0), np.int64)
    idx[used] = np.arange(used.size)
    X = P0[used]
    n = X.shape[0]

    class _M:
        points, tets = X, idx[right]

    g = TetGeometry.from_mesh(_M)
    lam, mu = lame(E, nu)
    Ke = element_stiffness(g, lam, mu)
    T = Ke.shape[0]
    dofs = (3 * _M.tets[:, :, None] + np.arange(3)).reshape(T, 12)
    K = sp.coo_matrix((Ke.ravel(), (np.repeat(dofs, 12, axis=1).ravel(), np.tile(dofs, (1, 12)).ravel())),
                      shape=(3 * n, 3 * n)).tocsr()
    tol = 1e-9 * max(span, depth)
    lig = np.flatnonzero((np.abs(X[:, 0]) < tol) & (X[:, 1] >= notch_depth - tol))
    tris = idx[m.groups["ligament"].entities]
    p = X[tris]
    a = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    area = np.zeros(n)
    for k in range(3):
        np.add.at(area, tris[:, k], a / 3.0)
    A = area[lig]
    Kp = penalty if penalty else 1e3 * E / band_size
    if softening == "xu_needleman":  # no elastic branch: the law's own initial slope
        Kp = math.e ** 2 * f_t ** 2 / G_F
    K = K + sp.coo_matrix((2 * Kp * A, (3 * lig, 3 * lig)), shape=(3 * n, 3 * n)).tocsr()
    load = np.flatnonzero((np.abs(X[:, 0]) < tol) & (np.abs(X[:, 1] - depth) < tol))
    sup = np.flatnonzero((np.abs(X[:, 0] - 0.5 * span) < tol) & (np.abs(X[:, 1]) < tol))
    fixed = np.zeros(3 * n, bool)
    fixed[3 * sup + 1] = fixed[3 * sup + 2] = fixed[3 * load + 1] = True
    free = np.flatnonzero(~fixed)
    pos = -np.ones(3 * n, np.int64)
    pos[free] = np.arange(free.size)
    lu = spl.splu(K[free][:, free].tocsc())
    ud = np.zeros(3 * n)
    ud[3 * load + 1] = -1.0
    ud[free] = lu.solve(-(K[free][:, fixed] @ ud[fixed]))
    rhs = np.zeros((free.size, lig.size))
    rhs[pos[3 * lig], np.arange(lig.size)] = 1.0
    Ul = lu.solve(rhs)
    Gm = Ul[pos[3 * lig], :]
    u0 = ud[3 * lig]
    Kl = K[3 * load + 1]
    R0 = -(Kl @ ud).sum()
    Uf = np.zeros((3 * n, lig.size))
    Uf[free] = Ul
    Rf = -(Kl @ Uf).sum(axis=0)
    w0 = f_t / Kp
    if softening == "linear":
        wf = 2.0 * G_F / f_t

        def env(w):
            return np.where(w <= w0, Kp * w, np.clip(f_t * (wf - w) / (wf - w0), 0.0, None))

        def denv(w):
            return np.where(w <= w0, Kp, np.where(w < wf, -f_t / (wf - w0), 0.0))
    elif softening == "xu_needleman":  # t = e f_t (w / dn) exp(-w / dn), G_F = e f_t dn, cut at 10 dn
        dn = G_F / (math.e * f_t)

        def env(w):
            x = np.maximum(w, 0.0) / dn
            return np.where(x < 10.0, math.e * f_t * x * np.exp(-x), 0.0)

        def denv(w):
            x = np.maximum(w, 0.0) / dn
            return np.where(x < 10.0, math.e * f_t / dn * (1.0 - x) * np.exp(-x), 0.0)
    elif softening == "petersson":  # Petersson's bilinear softening: f_t -> f_t/3 -> 0, kink 0.8, end 3.6 G'/f_t
        gp = G_F - 0.5 * f_t * w0
        w1, wc = w0 + 0.8 * gp / f_t, w0 + 3.6 * gp / f_t
        s1, s2 = f_t / 3.0, f_t

        def env(w):
            return np.where(w <= w0, Kp * w, np.where(w <= w1, s2 + (s1 - s2) * (w - w0) / (w1 - w0),
                                                      np.clip(s1 * (wc - w) / (wc - w1), 0.0, None)))

        def denv(w):
            return np.where(w <= w0, Kp, np.where(w <= w1, (s1 - s2) / (w1 - w0),
                                                  np.where(w < wc, -s1 / (wc - w1), 0.0)))
    elif softening == "exponential":
        gt = G_F - 0.5 * f_t * w0

        def env(w):
            return np.where(w <= w0, Kp * w, f_t * np.exp(-f_t * (w - w0) / gt))

        def denv(w):
            return np.where(w <= w0, Kp, -f_t * f_t / gt * np.exp(-f_t * (w - w0) / gt))
    else:
        raise ValueError(f"softening must be 'linear' or 'exponential', got {softening!r}")

    def trac(w, wm):
        s_old = np.where(wm > 0, env(wm) / np.maximum(wm, 1e-300), Kp)
        up = w > wm
        t = np.where(w <= 0, Kp * w, np.where(up, env(w), s_old * w))
        dt = np.where(w <= 0, Kp, np.where(up, denv(w), s_old))
        return t, dt

    u = np.zeros(lig.size)
    wm = np.zeros(lig.size)
    I = np.eye(lig.size)
    defl, load_out = [0.0], [0.0]
    for k in range(1, n_steps + 1):
        d = d_max * k / n_steps

        def resid(uu):
            t, dt = trac(2 * uu, wm)
            return uu - (d * u0 - Gm @ (A * (t - 2 * Kp * uu))), dt

        res, dt = resid(u)
        for _ in range(200):
            du = np.linalg.solve(I + Gm * (2 * A * (dt - Kp))[None, :], -res)
            r0, step = np.linalg.norm(res), 1.0
            while True:
                res1, dt1 = resid(u + step * du)
                if np.linalg.norm(res1) < (1 - 1e-4 * step) * r0 or step < 1e-6:
                    break
                step *= 0.5
            u, res, dt = u + step * du, res1, dt1
            if np.linalg.norm(res) <= 1e-12 * max(np.abs(u).max(), 1e-30):
                break
        w = 2 * u
        t, _ = trac(w, wm)
        wm = np.maximum(wm, w)
        defl.append(d)
        load_out.append(2.0 * (R0 * d + Rf @ (-A * (t - Kp * w))))
    return {"deflection": np.array(defl), "P": np.array(load_out), "softening": softening,
            "mesh": {"element_size": element_size, "band_size": band_size, "band_width": band_width,
                     "notch_width": notch_width, "n_ligament_nodes": int(lig.size)}}


#: the reference is computed on this mesh (converged within ~1 % for the linear law: element
#: 0.04/0.02/0.01 m with band 0.01/0.005/0.0025 m give 831/816/812 N at 0.365 mm)
REFERENCE_MESH = {"element_size": 0.02, "band_size": 0.005}


def _softening_of(law_name: str) -> str:
    if law_name == "exponential":
        return "xu_needleman"
    if law_name == "petersson_bilinear":
        return "petersson"
    return "exponential" if "exponential" in law_name else "linear"


def cohesive_reference_cached(run_dir, law: dict, mesh: dict, scenario, ref_mesh: dict = None) -> dict:
    """:func:`cohesive_reference` for the run's material, law and geometry on REFERENCE_MESH,
    cached in the run folder (``cohesive_reference.npz``)."""
    path = Path(run_dir) / "cohesive_reference.npz"
    softening = _softening_of(law["law"])
    key = json.dumps([law["G_c"], law["strength"], softening, scenario.material.young_modulus,
                      scenario.material.poisson_ratio, mesh.get("notch_width", 0.005), ref_mesh])
    if path.exists():
        z = np.load(path, allow_pickle=False)
        if str(z["key"]) == key:
            return {"deflection": z["deflection"], "P": z["P"], "softening": softening,
                    "mesh": json.loads(str(z["mesh"]))}
    ref = cohesive_reference(E=scenario.material.young_modulus, nu=scenario.material.poisson_ratio,
                             f_t=law["strength"], G_F=law["G_c"], softening=softening,
                             notch_width=mesh.get("notch_width", 0.005),
                             d_max=max(1.0e-3, 1.05 * 0.607e-3), **(ref_mesh or REFERENCE_MESH))
    np.savez(path, deflection=ref["deflection"], P=ref["P"], key=key, mesh=json.dumps(ref["mesh"]))
    return ref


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


def dcb_analysis(data) -> dict:
    sc_doc = data["scenario"]
    mesh = {**dict(length=0.1, arm_thickness=0.0015, width=0.02, crack_length=0.035),
            **{k: v for k, v in sc_doc["mesh"].items() if k != "generator"}}
    E = float(sc_doc["material"]["young_modulus"])
    nu = float(sc_doc["material"]["poisson_ratio"])
    plane_strain = any(ld.get("name") in ("front", "back") for ld in sc_doc.get("loads", []))
    Ep = E / (1 - nu**2) if plane_strain else E
    B, h, a0, L = mesh["width"], mesh["arm_thickness"], mesh["crack_length"], mesh["length"]
    law = law_mode_one(data)
    G = law["G_c"]
    P = load_curve(data, "load_top")
    op = gauge(data, "opening")
    t = data["time"]
    ip = int(np.argmax(P))
    Pc = dcb_initiation_load(a0, Ep, B, h, G)
    Pc_simple = dcb_initiation_load(a0, Ep, B, h, G, chi=0.0)
    s = data["summary"]
    ext = float(data["external_work"][-1])
    out = {
        "kind": "dcb", "law": law["law"], "G_c": G, "strength": law["strength"],
        "E_beam_theory": Ep, "plane_strain": plane_strain,
        "peak_load_N": float(P[ip]), "opening_at_peak_m": float(op[ip]),
        "cbt_peak_load_N": Pc, "simple_beam_peak_load_N": Pc_simple, "chi": CHI_KANNINEN,
        "peak_error": float(P[ip] / Pc - 1.0),
        **_smoothed_peak(op, P, Pc),
        "kinetic_ratio_prepeak": kinetic_ratio(data, ip),
        "added_mass_fraction": (s.get("mass_scaling") or {}).get("added_fraction", 0.0),
        "damping_alpha": s.get("damping_alpha", 0.0),
        "damping_work_J": float(data["damping"][-1]),
        "damping_work_over_external": float(data["damping"][-1] / ext) if ext else math.nan,
        "energy_balance_error": s.get("energy_balance_error"),
        "dissipated_J": float(data["dissipated"][-1]),
        "G_c_x_interface_J": G * B * (L - a0),
        "dissipated_over_Gc_interface": float(data["dissipated"][-1] / (G * B * (L - a0))),
        "wall_time_s": s.get("wall_time_s"), "n_steps": s.get("n_steps"), "n_tets": s.get("n_tets"),
        "dt": s.get("dt"), "loop_time_s": s.get("loop_time_s"),
    }
    # crack front from the deletion log: largest x of the deleted interface bonds so far
    d = data["deletions"]
    front = np.full(t.shape, a0)
    if d and len(d.get("time", [])):
        order = np.argsort(d["time"], kind="stable")
        on = np.abs(d["y"][order] - h) < 1e-6 * max(L, h)
        tt, xx = d["time"][order][on], d["x"][order][on]
        if tt.size:
            run_max = np.maximum.accumulate(xx)
            k = np.searchsorted(tt, t, side="right")
            front = np.where(k > 0, np.maximum(a0, run_max[np.maximum(k - 1, 0)]), a0)
        out["deleted_interface_fraction"] = float(on.mean())
        out["crack_started_at"] = (float(d["x"][order][0]), float(d["y"][order][0]))
    out["crack_length_final_m"] = float(front[-1])
    # propagation branch: after the peak, crack front between a0 + 3 h/... and L - 2 h
    es = mesh.get("element_size") or h / 3.0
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
    sc, model = _build_system(data)
    system = model.system
    out.update(_deleted_bond_energy(data, system, G))
    series = {"time": t, "P": P, "opening": op, "front": front, "branch": branch}
    return out, series, system, sc


# ============================================================================ plots
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_petersson(out_dir, res, series, label="GDEM run") -> list[Path]:
    plt = _plt()
    out_dir = Path(out_dir)
    paths = []
    scale = res.get("thickness_scale", 1.0)
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    ax.plot(series["deflection"] * 1e3, series["P"], "-", lw=1.4, label=label)
    if "reference" in series:
        r = series["reference"]
        ax.plot(r["deflection"] * 1e3, r["P"], "--", color="0.3", lw=1.2,
                label=f"same cohesive model, implicit continuum ({r['softening']} softening)")
    for e in res["reference_points"]:
        ax.errorbar(e["deflection"] * 1e3, e["reference"], yerr=0.05 * e["reference"], fmt="o", color="crimson",
                    capsize=4, label="Petersson / ssnp166 points (5 %)" if e is res["reference_points"][0] else None)
    ax.set_xlabel("mid-span deflection (mm)")
    ax.set_ylabel("load (N)")
    ax.set_xlim(0, max(1.0, float(series["deflection"].max()) * 1e3))
    ax.set_ylim(0, max(1000.0, float(series["P"].max()) * 1.1))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    ax.set_title(f"Petersson beam: load 0.365 mm {res['load_error_0365']:+.1%}, 0.607 mm {res['load_error_0607']:+.1%}")
    paths.append(_save(fig, out_dir / "load_deflection.png"))
    del scale
    if series.get("cmod") is not None:
        fig, ax = plt.subplots(figsize=(7.5, 4.8))
        ax.plot(series["cmod"] * 1e3, series["P"], "-", lw=1.4, label=label)
        ax.set_xlabel("crack mouth opening CMOD (mm)")
        ax.set_ylabel("load (N)")
        ax.grid(True, alpha=0.3)
        ax.set_xlim(left=0)
        ax.set_ylim(bottom=0)
        ax.legend(fontsize="small")
        ax.set_title("Petersson beam: load vs CMOD")
        paths.append(_save(fig, out_dir / "load_cmod.png"))
    ch = res.get("crack_history")
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    if ch and ch["time"]:
        ax.step(np.array(ch["time"]) * 1e3, np.array(ch["length"]) * 1e3, where="post", lw=1.4)
    ax.axhline(100.0, color="0.5", lw=0.8, ls=":")
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("crack length above the notch tip (mm)")
    ax.set_title("crack length from the deletion log (ligament 100 mm)")
    ax.grid(True, alpha=0.3)
    paths.append(_save(fig, out_dir / "crack_length.png"))
    return paths


def plot_dcb(out_dir, res, series, label="GDEM run") -> list[Path]:
    plt = _plt()
    out_dir = Path(out_dir)
    paths = []
    op, P = series["opening"], series["P"]
    sc = res
    d = np.linspace(1e-9, max(op.max(), 1e-6), 400)
    a0 = res["_a0"]
    ref = dcb_load_displacement(d, a0, sc["E_beam_theory"], res["_B"], res["_h"], res["G_c"])
    simple = dcb_load_displacement(d, a0, sc["E_beam_theory"], res["_B"], res["_h"], res["G_c"], chi=0.0)
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    ax.plot(op * 1e3, P, "-", lw=1.4, label=label)
    ax.plot(d * 1e3, ref, "--", color="0.2", lw=1.2, label="corrected beam theory (a + 0.64 h)")
    ax.plot(d * 1e3, simple, ":", color="0.5", lw=1.0, label="simple beam theory")
    if series["branch"].any():
        b = series["branch"]
        ax.plot(op[b] * 1e3, P[b], ".", ms=3, color="crimson", label="propagation branch (fitted)")
    ax.set_xlabel("opening at the load line (mm)")
    ax.set_ylabel("load (N)")
    ax.set_ylim(0, max(P.max(), ref.max()) * 1.15)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    ax.set_title(f"DCB: peak {res['peak_error']:+.1%} vs corrected beam theory")
    paths.append(_save(fig, out_dir / "load_deflection.png"))
    if series["branch"].sum() >= 5:
        b = series["branch"]
        fig, ax = plt.subplots(figsize=(6.5, 4.8))
        ax.loglog(op[b] * 1e3, P[b], ".", ms=3, label=f"run, fitted exponent {res['propagation_exponent']:.3f}")
        dd = np.geomspace(op[b].min(), op[b].max(), 50)
        ax.loglog(dd * 1e3, dcb_load_displacement(dd, a0, sc["E_beam_theory"], res["_B"], res["_h"], res["G_c"]),
                  "--", color="0.2", label="beam theory, exponent -1/2")
        ax.set_xlabel("opening (mm)")
        ax.set_ylabel("load (N)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize="small")
        ax.set_title("DCB propagation branch")
        paths.append(_save(fig, out_dir / "dcb_loglog.png"))
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    ax.plot(series["time"] * 1e3, series["front"] * 1e3, lw=1.4, label="crack front (deletion log)")
    E, B, h, G = sc["E_beam_theory"], res["_B"], res["_h"], res["G_c"]
    root = math.sqrt(E * h**3 * G / 12.0)
    a_bt = np.sqrt(np.maximum(op, 0.0) * E * h**3 / (8.0 * root)) - CHI_KANNINEN * h  # CBT a(delta) on the branch
    a_bt = np.where(a_bt >= a0, a_bt, np.nan)
    ax.plot(series["time"] * 1e3, a_bt * 1e3, "--", lw=1.0, label="corrected beam theory a(opening), steady growth")
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("crack length (mm)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    paths.append(_save(fig, out_dir / "crack_length.png"))
    return paths


def plot_energies(out_dir, data) -> Path:
    plt = _plt()
    t = data["time"] * 1e3
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for k, lab in (("external_work", "external work"), ("tet_strain", "tet strain"), ("bond", "bond recoverable"),
                   ("dissipated", "dissipated by bonds"), ("damping", "damping work"), ("kinetic", "kinetic"),
                   ("balance_residual", "balance residual")):
        ax.plot(t, data[k], lw=1.2, label=lab)
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("energy (J)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    ax.set_title("energy ledger")
    return _save(fig, Path(out_dir) / "energies.png")


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path


# ============================================================================ report entry
def report(run_dir, render: bool = True, with_reference: bool = True, merge_summary: bool = True,
           reference_mesh: dict | None = None) -> dict:
    """Analyse a finished Petersson or DCB run folder: figures, errors, fracture_report.json and a
    ``fracture`` entry in its summary.json. Returns the errors dict."""
    data = read_run(run_dir)
    gen = data["scenario"]["mesh"]["generator"]
    run_dir = Path(run_dir)
    if gen == "notched_beam":
        res, series, system, sc = petersson_analysis(data, with_reference=with_reference,
                                                     reference_mesh=reference_mesh)
        figs = plot_petersson(run_dir, res, series)
        window = ((-0.25, -1.0, -1.0), (0.25, 1.0, 1.0))
        camera = "xy"
    elif gen == "dcb":
        res, series, system, sc = dcb_analysis(data)
        m = {**dict(length=0.1, arm_thickness=0.0015, width=0.02, crack_length=0.035),
             **{k: v for k, v in data["scenario"]["mesh"].items() if k != "generator"}}
        res["_a0"], res["_B"], res["_h"] = m["crack_length"], m["width"], m["arm_thickness"]
        figs = plot_dcb(run_dir, res, series)
        for k in ("_a0", "_B", "_h"):
            res.pop(k)
        window = None
        camera = "xy"
    else:
        raise ValueError(f"{run_dir}: not a fracture scenario (mesh generator {gen!r})")
    figs.append(plot_energies(run_dir, data))
    if render:
        try:
            law = _law(data)
            G = res.get("G_F", res.get("G_c"))
            res["render"] = render_damage_png(data, system, law, G, run_dir / "damage.png", camera=camera,
                                              window=window, scale=100.0 if gen == "notched_beam" else 5.0)
            figs.append(run_dir / "damage.png")
        except Exception as exc:  # no display / VTK problems must not lose the numbers
            res["render_error"] = repr(exc)
    res["figures"] = [str(p.name) for p in figs]
    res.pop("crack_history", None) if False else None
    (run_dir / REPORT_NAME).write_text(json.dumps(_jsonable(res), indent=2) + "\n")
    if merge_summary:
        summ = data["summary"]
        summ["fracture"] = _jsonable({k: v for k, v in res.items() if k not in ("crack_history",)})
        (run_dir / "summary.json").write_text(json.dumps(summ, indent=2) + "\n")
    return res


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return _jsonable(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


# ============================================================================ running cases
def run_case(scenario: Path, out: Path, overrides=(), threads: int = 1, log=print, crack=None) -> dict:
    """``gdem run scenario --out out --set ...`` in a subprocess with ``threads`` numba threads
    (with ``crack = (group, factor)``: ``python -m gdem_fracture.fracture_report --run ...
    --crack-path group --bulk-factor factor``); returns its summary with ``wall_time_measured_s``
    and ``cpu_time_s`` (user + system of the child) added."""
    if crack is None:
        cmd = [sys.executable, "-m", "gdem_fracture", "run", str(scenario), "--out", str(out)]
    else:
        cmd = [sys.executable, "-m", "gdem_fracture.fracture_report", "--run", str(scenario), "--out", str(out),
               "--crack-path", crack[0], "--bulk-factor", repr(float(crack[1])), "--no-render"]
    for o in overrides:
        cmd += ["--set", o]
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    log("  $ " + " ".join(cmd[2:]))
    proc = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise RuntimeError(f"run failed ({proc.returncode}): {' '.join(cmd)}\n{proc.stdout[-2000:]}")
    summ = json.loads((Path(out) / "summary.json").read_text())
    summ["wall_time_measured_s"] = wall
    summ["cpu_time_s"] = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    (Path(out) / "summary.json").write_text(json.dumps(summ, indent=2) + "\n")
    return summ


# ============================================================================ crack path
#: bond parameters that scale a law's strength / fracture energy (the stiffness is kept)
_STRENGTHS = {"bilinear": ("strength_normal", "strength_shear", "G_Ic", "G_IIc"),
              "linear_softening": ("sigma_c",), "petersson_bilinear": ("sigma_c", "G_c"),
              "exponential_softening": ("sigma_c", "G_c")}


def bulk_parameters(law_name: str, params: dict, factor: float) -> dict:
    """Bond parameters for the bonds OFF the crack path: ``factor`` x the strengths (and, for
    laws with a fracture energy parameter, x the fracture energy), the elastic stiffness kept.
    The exponential (Xu-Needleman) law has no separate stiffness: its bulk bonds get
    sigma_max x factor and delta_n / factor (k0 x factor^2, same G_c), so they are also stiffer."""
    p = dict(params)
    if law_name in _STRENGTHS:
        return {k: factor * float(p[k]) for k in _STRENGTHS[law_name]}
    if law_name == "exponential":
        return {"sigma_max": factor * float(p["sigma_max"]), "delta_n": float(p["delta_n"]) / factor}
    raise ValueError(f"no bulk rule for bond law {law_name!r}")


class crack_path:
    """Context manager: while active, particle systems built by ``gdem_fracture.model_builder``
    give the bonds whose face is NOT in face group ``group`` the parameters of
    :func:`bulk_parameters` (``factor`` x stronger), i.e. the crack can only run along the group
    (the cohesive-interface model: bonds on the path, a bulk that does not break).

    This is a workaround: the engine has one parameter set for all bonds; the per-bond parameter
    arrays used here are the engine's own mechanism for random fields (ParticleSystem accepts
    name -> (n_bonds,) arrays in the face_adjacency order)."""

    def __init__(self, group: str, factor: float):
        self.group, self.factor = group, float(factor)
        self.info = {}

    def __enter__(self):
        import gdem_fracture.model_builder as mb
        from gdem_fracture.mesh.checks import FACE_NODES, face_adjacency
        from gdem_fracture.scene import GroupSelector
        from gdem_fracture.selectors import face_mask

        self._mb, self._orig = mb, mb.ParticleSystem
        orig, me = self._orig, self

        def factory(mesh, material, law, law_parameters, *args, **kw):
            pairs, faces = face_adjacency(mesh.tets)
            triplets = mesh.tets[pairs[:, 0][:, None], FACE_NODES[faces[:, 0]]]
            on = face_mask(mesh, triplets, GroupSelector(me.group))
            scal = {k: float(np.max(v)) for k, v in law_parameters.items()}
            bulk = bulk_parameters(law.name, scal, me.factor)
            p = dict(law_parameters)
            for k, v in bulk.items():
                p[k] = np.where(on, np.broadcast_to(np.asarray(law_parameters[k], float), on.shape), v)
            me.info = {"group": me.group, "factor": me.factor, "bonds_on_path": int(on.sum()),
                       "bonds_off_path": int((~on).sum()), "bulk_parameters": bulk}
            return orig(mesh, material, law, p, *args, **kw)

        mb.ParticleSystem = factory
        return self

    def __exit__(self, *exc):
        self._mb.ParticleSystem = self._orig
        return False


def run_with_crack_path(scenario, out, overrides=(), group: str | None = None, factor: float = 4.0,
                        progress: bool = False, log=print) -> dict:
    """``gdem run`` in this process, optionally with a prescribed crack path (see
    :class:`crack_path`); the path is recorded in summary.json under ``crack_path``."""
    from gdem_fracture.run import run_scenario

    if group is None:
        return run_scenario(scenario, overrides, out=out, progress=progress, log=log)
    with crack_path(group, factor) as cp:
        summ = run_scenario(scenario, overrides, out=out, progress=progress, log=log)
    summ["crack_path"] = cp.info
    (Path(out) / "summary.json").write_text(json.dumps(_jsonable(summ), indent=2) + "\n")
    return summ


# ============================================================================ benchmarks
SCEN = ROOT / "scenarios"
DOC = ROOT / "docs" / "fracture-benchmarks.md"
FIG = ROOT / "docs" / "figures" / "fracture"
COMMAND = "python -m gdem_fracture.fracture_report --benchmarks"

#: the crack path each scenario is meant to run with (fracture_report --run ... --crack-path)
CRACK_PATHS = {"petersson_beam.toml": ("ligament", 4.0), "petersson_beam_coarse.toml": ("ligament", 4.0),
               "dcb_mode1.toml": ("interface", 4.0), "dcb_mode1_coarse.toml": ("interface", 4.0)}
#: the exponential (Xu-Needleman) law has no separate stiffness; its bulk bonds get sigma x f and
#: delta_n / f, i.e. k0 x f^2: f = 16 brings k0 = e^2 f_t^2 / G_F = 6.6e11 N/m^3 to ~1.7e14
XN_FACTOR = 16.0

#: (name, group, scenario file[@law], overrides, what, crack path or None = the scenario's).
#: Petersson: mesh size x loading time; separation (energy check); one law for all bonds;
#: the three laws at equal G_F on the coarse mesh with the full loading. DCB: two mesh sizes.
CASES = [
    ("petersson_coarse", "petersson", "petersson_beam_coarse.toml", (), "coarse mesh, fast loading (the test)", None),
    ("petersson_coarse_slow", "petersson", "petersson_beam_coarse.toml",
     ("loads.0.time_function.value=@V_SLOW", "loads.0.time_function.duration=@T_SLOW", "time.end=@END_SLOW",
      "time.output_interval=1.0e-4"), "coarse mesh, the full scenario's loading", None),
    ("petersson_full_fast", "petersson", "petersson_beam.toml",
     ("loads.0.time_function.value=@V_FAST", "loads.0.time_function.duration=@T_FAST", "time.end=@END_FAST",
      "time.output_interval=5.0e-5"), "full mesh, the coarse scenario's loading", None),
    ("petersson_full", "petersson", "petersson_beam.toml", (), "the full scenario", None),
    ("petersson_coarse_one_law", "petersson_other", "petersson_beam_coarse.toml", (),
     "coarse, fast, one law for every bond (plain gdem run)", ("", 0.0)),
    ("petersson_separation", "petersson_other", "petersson_beam_coarse.toml",
     ("loads.0.time_function.value=0.1", "loads.0.time_function.duration=0.01", "time.end=0.105",
      "output.field_interval=0.0105"), "coarse, 0.1 m/s to 10 mm: energy as the ligament separates", None),
    ("law_exponential_softening", "laws", "petersson_beam_coarse.toml",
     ("loads.0.time_function.value=@V_SLOW", "loads.0.time_function.duration=@T_SLOW", "time.end=@END_SLOW",
      "time.output_interval=1.0e-4"), "exponential softening, the scenario's law (= petersson_coarse_slow)", None),
    ("law_petersson_bilinear", "laws", "petersson_beam_coarse.toml@petersson_bilinear",
     ("loads.0.time_function.value=@V_SLOW", "loads.0.time_function.duration=@T_SLOW", "time.end=@END_SLOW",
      "time.output_interval=1.0e-4"), "Petersson's bilinear softening, same G_F, f_t and K", None),
    ("law_linear_softening", "laws", "petersson_beam_coarse.toml@linear_softening",
     ("loads.0.time_function.value=@V_SLOW", "loads.0.time_function.duration=@T_SLOW", "time.end=@END_SLOW",
      "time.output_interval=1.0e-4"), "linear softening, same G_F, f_t and K", None),
    ("dcb_coarse", "dcb", "dcb_mode1_coarse.toml", (), "coarse DCB (the test)", None),
    ("dcb_full_fast", "dcb", "dcb_mode1.toml",
     ("loads.0.time_function.value=0.25", "loads.1.time_function.value=0.25", "loads.0.time_function.duration=0.0015",
      "loads.1.time_function.duration=0.0015", "time.end=0.01075", "output.field_interval=0.001075"),
     "full mesh, loading twice as fast", None),
    ("dcb_full", "dcb", "dcb_mode1.toml", (), "the full DCB scenario", None),
    ("dcb_separation", "dcb_other", "dcb_mode1_coarse.toml", ("time.end=0.0075", "output.field_interval=0.00075"),
     "coarse DCB opened to 7 mm: the interface separated up to the held far end", None),
]


def _scenario_doc(name: str) -> dict:
    import tomllib

    return tomllib.loads((SCEN / name).read_text())


def _loading(doc: dict) -> tuple[float, float, float]:
    tf = doc["loads"][0]["time_function"]
    return float(tf["value"]), float(tf["duration"]), float(doc["time"]["end"])


def _mode_one_of(b: dict) -> tuple[float, float, float]:
    """(G_Ic, strength, G_IIc / G_Ic) of a scenario's [bond] table."""
    law = b["law"]
    if law == "bilinear":
        return float(b["G_Ic"]), float(b["strength_normal"]), float(b["G_IIc"]) / float(b["G_Ic"])
    if law == "linear_softening":
        return 0.5 * float(b["sigma_c"]) * float(b["delta_c"]), float(b["sigma_c"]), float(b.get("kappa", 1.0))
    if law in ("petersson_bilinear", "exponential_softening"):
        return float(b["G_c"]), float(b["sigma_c"]), float(b.get("kappa", 1.0))
    raise ValueError(f"no mode-I rule for bond law {law!r}")


def law_variant(doc: dict, law: str) -> dict:
    """The scenario document with its bond law replaced by ``law`` at the same mode-I fracture
    energy G_Ic, strength and ratio G_IIc / G_Ic: the laws with an elastic branch keep the
    penalty stiffness K (bilinear: shear strength N sqrt(G_IIc / G_Ic), Turon's consistency,
    BK exponent 2); the exponential (Xu-Needleman) law has no separate stiffness,
    k0 = e sigma_max / delta_n = e^2 sigma_max^2 / G follows from G and the strength."""
    import copy

    d = copy.deepcopy(doc)
    b = d["bond"]
    if b["law"] == law:
        return d
    G, N, kappa = _mode_one_of(b)
    keep = {"unbonded": b["unbonded"]} if "unbonded" in b else {}
    if law == "linear_softening":
        new = dict(law="linear_softening", sigma_c=N, delta_c=2 * G / N, beta=1.0,
                   kappa=kappa, stiffness=b["stiffness"], penalty=b["stiffness"])
    elif law in ("petersson_bilinear", "exponential_softening"):
        new = dict(law=law, sigma_c=N, G_c=G, kappa=kappa, stiffness=b["stiffness"], penalty=b["stiffness"])
    elif law == "bilinear":
        new = dict(law="bilinear", stiffness=b["stiffness"], strength_normal=N, strength_shear=N * math.sqrt(kappa),
                   G_Ic=G, G_IIc=kappa * G, bk_eta=2.0)
    elif law == "exponential":
        new = dict(law="exponential", sigma_max=N, delta_n=G / (math.e * N), beta=1.0, failure_ratio=10.0)
    else:
        raise ValueError(law)
    d["bond"] = {**new, **keep}
    d["scenario"]["name"] = f"{d['scenario']['name']}_{law}"
    return d


def to_toml(doc: dict) -> str:
    """A scenario document (dict of sections) as TOML text (tables, arrays of tables, inline tables)."""
    def val(x):
        if isinstance(x, bool):
            return "true" if x else "false"
        if isinstance(x, (int, float)):
            return repr(x)
        if isinstance(x, str):
            return json.dumps(x)
        if isinstance(x, list):
            return "[" + ", ".join(val(y) for y in x) + "]"
        if isinstance(x, dict):
            return "{ " + ", ".join(f"{k} = {val(y)}" for k, y in x.items()) + " }"
        raise TypeError(type(x))

    out = []
    for sec, body in doc.items():
        if isinstance(body, list):
            for item in body:
                out.append(f"[[{sec}]]")
                out += [f"{k} = {val(v)}" for k, v in item.items()]
                out.append("")
            continue
        out.append(f"[{sec}]")
        subs = []
        for k, v in body.items():
            if isinstance(v, list) and v and all(isinstance(i, dict) for i in v):
                subs.append((k, v))
            else:
                out.append(f"{k} = {val(v)}")
        out.append("")
        for k, items in subs:
            for item in items:
                out.append(f"[[{sec}.{k}]]")
                out += [f"{kk} = {val(vv)}" for kk, vv in item.items()]
                out.append("")
    return "\n".join(out)


def _toml_inline(d) -> str:
    def v(x):
        if isinstance(x, dict):
            return "{ " + ", ".join(f"{k} = {v(y)}" for k, y in x.items()) + " }"
        if isinstance(x, str):
            return json.dumps(x)
        return repr(float(x)) if isinstance(x, float) else str(x)
    return v(d)


def _case_overrides(overrides, docs) -> list[str]:
    full, coarse = docs["petersson_beam.toml"], docs["petersson_beam_coarse.toml"]
    vs, ts, es = _loading(full)
    vf, tf, ef = _loading(coarse)
    sub = {"@V_SLOW": vs, "@T_SLOW": ts, "@END_SLOW": es, "@V_FAST": vf, "@T_FAST": tf, "@END_FAST": ef}
    out = []
    for o in overrides:
        k, val = o.split("=", 1)
        out.append(f"{k}={sub[val]!r}" if val in sub else o)
    return out


def benchmarks(work: Path, only=(), run: bool = True, render: bool = True, log=print) -> list[dict]:
    """Run (or collect) every case of CASES, report on each and write DOC with its figures."""
    work = Path(work)
    docs = {n: _scenario_doc(n) for n in CRACK_PATHS}
    rows = []
    for name, group, scen, overrides, what, crack in CASES:
        out = work / name
        if name == "law_exponential_softening" and not (out / "summary.json").exists():
            out = work / "petersson_coarse_slow"  # the same run
        ov = _case_overrides(overrides, docs)
        crack = CRACK_PATHS.get(scen.split("@")[0]) if crack is None else (crack if crack[0] else None)
        path = SCEN / scen
        if "@" in scen:  # a law variant: written next to its run
            base, law = scen.split("@")
            out.mkdir(parents=True, exist_ok=True)
            path = out / f"{Path(base).stem}_{law}.toml"
            path.write_text(to_toml(law_variant(docs[base], law)))
        if run and (not only or name in only) and out.name == name:
            log(f"[{name}] {what}")
            run_case(path, out, ov, log=log, crack=crack)
        if not (out / "summary.json").exists():
            log(f"[{name}] no finished run in {out}: skipped")
            continue
        res = report(out, render=render)
        summ = json.loads((out / "summary.json").read_text())
        rows.append({"name": name, "group": group, "scenario": scen, "overrides": ov, "what": what, "crack": crack,
                     "dir": str(out), "res": res, "cpu_time_s": summ.get("cpu_time_s"),
                     "wall_time_s": summ.get("wall_time_measured_s", summ.get("wall_time_s"))})
        for f in res.get("figures", []):
            src = out / f
            if src.exists():
                FIG.mkdir(parents=True, exist_ok=True)
                (FIG / f"{name}_{f}").write_bytes(src.read_bytes())
    write_benchmark_doc(rows, work)
    return rows


def _fmt(x, spec="+.1%"):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return format(x, spec)


def _plot_error_vs_time(rows) -> Path | None:
    pts = [r for r in rows if r["group"] == "petersson"]
    if not pts:
        return None
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.0, 4.5))
    for key, mk, lab in (("load_error_0365", "o", "0.365 mm (774 N)"), ("load_error_0607", "s", "0.607 mm (598 N)")):
        for r in pts:
            e = r["res"].get(key)
            t = r["cpu_time_s"] or r["wall_time_s"]
            if e is not None and math.isfinite(e):
                ax.plot(t, abs(e) * 100, mk, color="C0" if key.endswith("0365") else "C1")
                ax.annotate(r["name"].replace("petersson_", ""), (t, abs(e) * 100), fontsize=7,
                            textcoords="offset points", xytext=(4, 3))
        ax.plot([], [], mk, color="C0" if key.endswith("0365") else "C1", label=lab)
    ax.axhline(5.0, color="crimson", lw=0.8, ls="--", label="5 % floor")
    ax.set_xscale("log")
    ax.set_xlabel("run time, CPU s (1 thread)")
    ax.set_ylabel("|load error| (%)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    ax.set_title("Petersson beam: error against run time")
    return _save(fig, FIG / "petersson_error_vs_time.png")


def _plot_overlay(rows, group, xkey, path, xlabel, title) -> Path | None:
    sel = [r for r in rows if r["group"] == group]
    if not sel:
        return None
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    for r in sel:
        data = read_run(r["dir"])
        if group != "dcb":
            x, P = gauge(data, "deflection"), load_curve(data, "load")
        else:
            x, P = gauge(data, "opening"), load_curve(data, "load_top")
        ax.plot(x * 1e3, P, lw=1.2, label=r["name"])
    if group != "dcb":
        for d, p in PETERSSON["points"]:
            ax.errorbar(d * 1e3, p, yerr=0.05 * p, fmt="o", color="crimson", capsize=4)
    else:
        doc = read_run(sel[0]["dir"])
        res = sel[0]["res"]
        m = doc["scenario"]["mesh"]
        dd = np.linspace(1e-7, max(gauge(doc, "opening").max(), 1e-6), 300)
        ax.plot(dd * 1e3, dcb_load_displacement(dd, m["crack_length"], res["E_beam_theory"], m["width"],
                                                m["arm_thickness"], res["G_c"]), "k--", lw=1.0,
                label="corrected beam theory")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("load (N)")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    ax.set_title(title)
    return _save(fig, path)


def write_benchmark_doc(rows, work: Path | None = None) -> Path:
    FIG.mkdir(parents=True, exist_ok=True)
    figs = [_plot_error_vs_time(rows),
            _plot_overlay(rows, "petersson", "deflection", FIG / "petersson_overlay.png", "mid-span deflection (mm)",
                          "Petersson beam: all runs"),
            _plot_overlay(rows, "dcb", "opening", FIG / "dcb_overlay.png", "opening (mm)", "DCB: mesh sizes"),
            _plot_overlay(rows, "laws", "deflection", FIG / "petersson_laws.png", "mid-span deflection (mm)",
                          "Petersson beam (coarse mesh, full loading): three laws at equal G_F")]
    L = [f"# Fracture benchmarks: error against run time", "",
         f"<!-- Generated by `{COMMAND}` (fracture_report.write_benchmark_doc). Do not edit by hand. -->", "",
         f"Generated by `{COMMAND}` on {time.strftime('%Y-%m-%d')} (runs every case in `--work`, default "
         "`results/fracture_benchmarks`; `--only NAME,...` reruns some, `--no-run` rewrites this page from the "
         "finished runs). Each case is a `gdem run` of a scenario "
         "in `scenarios/` (with the `--set` overrides listed) on one numba thread; *CPU* is the run's "
         "user + system time, *wall* its elapsed time (the machine was shared, so wall >= CPU). "
         "Errors are signed (run - reference) / reference.", ""]
    pet = [r for r in rows if r["group"] in ("petersson", "petersson_other", "laws")]
    if pet:
        L += ["## Petersson notched beam (reference: 774 N at 0.365 mm, 598 N at 0.607 mm, 5 %)", "",
              "| case | what | tets | steps | 0.365 mm | 0.607 mm | peak (N) | vs implicit same law, 0.365 / 0.607 / peak | "
              "KE/U pre-peak | added mass | damping / ext. work | dissipated / G_F A_lig (off the hinge) | energy on ligament | "
              "balance | CPU s | wall s |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in pet:
            e = r["res"]
            L.append(f"| {r['name']} | {r['what']} | {e.get('n_tets')} | {e.get('n_steps')} | "
                     f"{_fmt(e.get('load_error_0365'))} | {_fmt(e.get('load_error_0607'))} | "
                     f"{e.get('peak_load_N', float('nan')):.0f} | {_fmt(e.get('run_vs_cohesive_reference_0365'))} / "
                     f"{_fmt(e.get('run_vs_cohesive_reference_0607'))} / {_fmt(e.get('run_vs_cohesive_reference_peak'))} | "
                     f"{_fmt(e.get('kinetic_ratio_prepeak'), '.1%')} | {_fmt(e.get('added_mass_fraction'), '.1%')} | "
                     f"{_fmt(e.get('damping_work_over_external'), '.1%')} | {_fmt(e.get('dissipated_over_GF_ligament'), '.3f')} ({_fmt(e.get('dissipated_over_GF_ligament_off_hinge'), '.3f')}) | "
                     f"{_fmt(e.get('ligament_energy_share'), '.0%')} | {_fmt(e.get('energy_balance_error'), '.1e')} | "
                     f"{_fmt(r['cpu_time_s'], '.0f')} | {_fmt(r['wall_time_s'], '.0f')} |")
        ref = next((r["res"].get("cohesive_reference") for r in pet if r["res"].get("cohesive_reference")), None)
        if ref:
            L += ["", f"Implicit continuum computation of the same cohesive law ({ref['softening']} softening, mesh "
                  f"{ref['mesh']['element_size']} / {ref['mesh']['band_size']} m): {ref['load_0365']:.0f} N at 0.365 mm, "
                  f"{ref['load_0607']:.0f} N at 0.607 mm, peak {ref['peak_load_N']:.0f} N "
                  f"(`fracture_report.cohesive_reference`)."]
        L += ["", "*dissipated / G_F A_lig*: the energy the bonds dissipated over G_F x the ligament area; in "
              "brackets over G_F x the part of the ligament off the hinge. In three-point bending the two halves "
              "rotate about the top line under the load, whose node pairs stay closed (in compression), so the "
              "ligament never separates completely: the hinge holds "
              + ", ".join(sorted({f"{r['res']['ligament_hinge_share']:.2%}" for r in pet
                                  if r["res"].get("ligament_hinge_share") is not None}))
              + " of the ligament's (lumped) area on these meshes, and the separation case shows the rest "
              "dissipating G_F x its area."]
        L.append("")
    dcb = [r for r in rows if r["group"] in ("dcb", "dcb_other")]
    if dcb:
        L += ["## Mode-I DCB (reference: corrected beam theory, a + 0.64 h)", "",
              "| case | what | tets | steps | peak vs CBT: raw maximum / averaged over 0.1 mm of opening | "
              "exponent (-0.5) | branch load error (mean) | "
              "dissipated / G_c B (L - a0) | KE/U pre-peak | balance | CPU s | wall s |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in dcb:
            e = r["res"]
            L.append(f"| {r['name']} | {r['what']} | {e.get('n_tets')} | {e.get('n_steps')} | {_fmt(e.get('peak_error'))} / "
                     f"{_fmt(e.get('peak_error_smoothed'))} | "
                     f"{_fmt(e.get('propagation_exponent'), '.3f')} | {_fmt(e.get('propagation_load_error_mean'), '.1%')} | "
                     f"{_fmt(e.get('dissipated_over_Gc_interface'), '.3f')} | {_fmt(e.get('kinetic_ratio_prepeak'), '.1%')} | "
                     f"{_fmt(e.get('energy_balance_error'), '.1e')} | {_fmt(r['cpu_time_s'], '.0f')} | "
                     f"{_fmt(r['wall_time_s'], '.0f')} |")
        L.append("")
    L += ["## Figures", ""]
    for f in figs:
        if f is not None:
            L.append(f"![{f.stem}](figures/fracture/{f.name})")
    for r in rows:
        for f in ("load_deflection.png", "damage.png"):
            if (FIG / f"{r['name']}_{f}").exists():
                L.append(f"![{r['name']} {f}](figures/fracture/{r['name']}_{f})")
    L += ["", "## Cases", ""]
    for r in rows:
        base, _, law = r["scenario"].partition("@")
        how = (f"python -m gdem_fracture.fracture_report --run scenarios/{base}"
               + (f" --crack-path {r['crack'][0]} --bulk-factor {r['crack'][1]:g}" if r.get("crack") else "")
               if r.get("crack") else f"gdem run scenarios/{base}")
        L.append(f"* `{r['name']}`: `{how}" + "".join(f" --set '{o}'" for o in r["overrides"]) + "`"
                 + (f", bond law replaced by `{law}` (`fracture_report.law_variant`)" if law else ""))
    DOC.write_text("\n".join(L) + "\n")
    return DOC


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gdem_fracture.fracture_report",
                                 description="Fracture post-processing and benchmarks (Petersson beam, DCB).")
    ap.add_argument("runs", nargs="*", help="finished run folders to report on")
    ap.add_argument("--benchmarks", action="store_true", help="run the error vs run time study and write "
                    "docs/fracture-benchmarks.md")
    ap.add_argument("--work", default="results/fracture_benchmarks", help="folder for the benchmark runs")
    ap.add_argument("--only", default="", help="comma-separated benchmark case names to (re)run")
    ap.add_argument("--no-run", action="store_true", help="benchmarks: only collect finished runs and write the doc")
    ap.add_argument("--no-render", action="store_true")
    ap.add_argument("--run", metavar="SCENARIO", help="run SCENARIO (like gdem run) then report on it")
    ap.add_argument("--out", help="--run: output folder (default results/<scenario name>)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="--run: scenario override")
    ap.add_argument("--crack-path", metavar="GROUP", help="--run: only the bonds on face group GROUP can crack "
                    "(the others get --bulk-factor x their strength and fracture energy)")
    ap.add_argument("--bulk-factor", type=float, default=4.0)
    ap.add_argument("--progress", action="store_true")
    args = ap.parse_args(argv)
    if args.run:
        from gdem_fracture.scenario import load_scenario

        out = Path(args.out) if args.out else Path("results") / load_scenario(args.run, args.set).name
        run_with_crack_path(args.run, out, args.set, args.crack_path, args.bulk_factor, progress=args.progress)
        args.runs = [str(out)] + list(args.runs)
    if args.benchmarks:
        only = [c for c in args.only.split(",") if c]
        benchmarks(Path(args.work), only=only, run=not args.no_run, render=not args.no_render)
    for r in args.runs:
        res = report(r, render=not args.no_render)
        print(json.dumps(_jsonable({k: v for k, v in res.items() if k != "crack_history"}), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
