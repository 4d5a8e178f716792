"""Figures of the fracture report (:mod:`gdem_fracture.report.fracture`).

matplotlib is imported when a figure is drawn, pyvista when the damage is rendered.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from gdem_fracture.reference.fracture import CHI_KANNINEN, dcb_load_displacement


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path


def plot_notched_beam(out_dir, res, series, label="GDEM run") -> list[Path]:
    """load_deflection.png (with the implicit same-law reference, and Petersson's points when the
    beam is his), load_cmod.png (with a cmod gauge), crack_length.png."""
    plt = _plt()
    out_dir = Path(out_dir)
    paths = []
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
    ref_top = float(series["reference"]["P"].max()) if "reference" in series else 0.0
    ax.set_xlim(0, float(series["deflection"].max()) * 1e3 * 1.05 or 1.0)
    ax.set_ylim(0, max(float(series["P"].max()), ref_top, *(e["reference"] for e in res["reference_points"])) * 1.15)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    if res["published_reference"]["available"]:
        ax.set_title(f"Petersson beam: load 0.365 mm {res['load_error_0365']:+.1%}, "
                     f"0.607 mm {res['load_error_0607']:+.1%}")
    else:
        g = res["geometry"]
        ax.set_title(f"notched beam {g['span']:g} x {g['depth']:g} m, notch {g['notch_depth']:g} m "
                     "(no published reference)", fontsize="medium")
    paths.append(save(fig, out_dir / "load_deflection.png"))
    if series.get("cmod") is not None:
        fig, ax = plt.subplots(figsize=(7.5, 4.8))
        ax.plot(series["cmod"] * 1e3, series["P"], "-", lw=1.4, label=label)
        ax.set_xlabel("crack mouth opening CMOD (mm)")
        ax.set_ylabel("load (N)")
        ax.grid(True, alpha=0.3)
        ax.set_xlim(left=0)
        ax.set_ylim(bottom=0)
        ax.legend(fontsize="small")
        ax.set_title("notched beam: load vs CMOD")
        paths.append(save(fig, out_dir / "load_cmod.png"))
    ch = res.get("crack_history")
    lig = (res["geometry"]["depth"] - res["geometry"]["notch_depth"]) * 1e3
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    if ch and ch["time"]:
        ax.step(np.array(ch["time"]) * 1e3, np.array(ch["length"]) * 1e3, where="post", lw=1.4)
    ax.axhline(lig, color="0.5", lw=0.8, ls=":")
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("crack length above the notch tip (mm)")
    ax.set_title(f"crack length from the {res.get('crack_log', 'deletion log')} (ligament {lig:g} mm)")
    ax.grid(True, alpha=0.3)
    paths.append(save(fig, out_dir / "crack_length.png"))
    return paths


def plot_dcb(out_dir, res, series, label="GDEM run") -> list[Path]:
    """load_deflection.png (load vs opening with corrected and simple beam theory),
    dcb_loglog.png (propagation branch), crack_length.png."""
    plt = _plt()
    out_dir = Path(out_dir)
    paths = []
    op, P = series["opening"], series["P"]
    g = res["geometry"]
    a0, B, h, G, E = g["crack_length"], g["width"], g["arm_thickness"], res["G_c"], res["E_beam_theory"]
    d = np.linspace(1e-9, max(op.max(), 1e-6), 400)
    ref = dcb_load_displacement(d, a0, E, B, h, G)
    simple = dcb_load_displacement(d, a0, E, B, h, G, chi=0.0)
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
    paths.append(save(fig, out_dir / "load_deflection.png"))
    if series["branch"].sum() >= 5:
        b = series["branch"]
        fig, ax = plt.subplots(figsize=(6.5, 4.8))
        ax.loglog(op[b] * 1e3, P[b], ".", ms=3, label=f"run, fitted exponent {res['propagation_exponent']:.3f}")
        dd = np.geomspace(op[b].min(), op[b].max(), 50)
        ax.loglog(dd * 1e3, dcb_load_displacement(dd, a0, E, B, h, G), "--", color="0.2",
                  label="beam theory, exponent -1/2")
        ax.set_xlabel("opening (mm)")
        ax.set_ylabel("load (N)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize="small")
        ax.set_title("DCB propagation branch")
        paths.append(save(fig, out_dir / "dcb_loglog.png"))
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    ax.plot(series["time"] * 1e3, series["front"] * 1e3, lw=1.4,
            label=f"crack front ({res.get('crack_log', 'deletion log')})")
    root = math.sqrt(E * h**3 * G / 12.0)
    a_bt = np.sqrt(np.maximum(op, 0.0) * E * h**3 / (8.0 * root)) - CHI_KANNINEN * h  # CBT a(delta) on the branch
    a_bt = np.where(a_bt >= a0, a_bt, np.nan)
    ax.plot(series["time"] * 1e3, a_bt * 1e3, "--", lw=1.0, label="corrected beam theory a(opening), steady growth")
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("crack length (mm)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    paths.append(save(fig, out_dir / "crack_length.png"))
    return paths


def plot_energies(out_dir, data) -> Path:
    plt = _plt()
    t = data["time"] * 1e3
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    what = "cohesive faces" if data.get("mode") == "adaptive" else "bonds"
    for k, lab in (("external_work", "external work"), ("tet_strain", "tet strain"),
                   ("bond", f"{what} recoverable"), ("dissipated", f"dissipated by {what}"),
                   ("damping", "damping work"), ("kinetic", "kinetic"), ("balance_residual", "balance residual")):
        ax.plot(t, data[k], lw=1.2, label=lab)
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("energy (J)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    ax.set_title("energy ledger")
    return save(fig, Path(out_dir) / "energies.png")


def _last_snapshot(run_dir):
    """(time, displacement (n, 3)) of the last field snapshot, or None."""
    from gdem_fracture.output.field_snapshots import read_snapshot, snapshot_names

    names = snapshot_names(run_dir)
    if not names:
        return None
    t, a = read_snapshot(run_dir, names[-1], ("displacement",))
    return t, a["displacement"]


def render_damage_png(data, system, law, G_c: float, path_png, camera="xy", window=None, title="",
                      scale: float = 200.0) -> dict:
    """3-D render of the body near the crack, coloured per tet by the largest damage of its bonds
    (energy-based: dissipated / G_c where the law keeps the dissipated energy, else its damage
    variable; deleted bonds count 1), broken faces in gold, displacements magnified."""
    from gdem_fracture.output.render import render_damage
    from gdem_fracture.report.fracture import _checkpoint_state

    ck = _checkpoint_state(data["dir"])
    b = system.assembly.bonds
    dmg = np.zeros(b.n)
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
        broken = faces[np.concatenate([inwin, inwin])]
    render_damage(path_png, pts, cells[keep], u, tet_d[keep], scale=scale,
                  title=title or f"bond damage at t = {t_state * 1e3:.1f} ms", camera=camera,
                  broken_faces=broken, scalar_title="damage")
    return {"render_time_s": t_state, "render_damage_time_s": t_damage,
            "render_from": "checkpoint" if ck is not None else "deletion log",
            "bonds_damaged_over_half": int(np.count_nonzero(dmg > 0.5))}


# ---------------------------------------------------------------------------- adaptive runs
def render_adaptive_damage_png(data, system, faces, G_c: float, path_png, camera="xy", window=None, title="",
                               scale: float = 200.0) -> dict:
    """damage.png of an adaptive run (the counterpart of :func:`render_damage_png`): the body on
    the tet corners (the field snapshots' exploded topology, so the cracks show as gaps),
    displaced x ``scale`` (the last field snapshot, else the checkpoint), each tet coloured by
    the largest damage of the cohesive faces it touches -- energy-based as for the bonds:
    dissipated / G_c per node pair where the law keeps the dissipated energy, else its damage
    variable; the pre-crack counts 0, as the particle report's unbonded faces --, the faces
    separated during the run (every node pair at damage 1) in gold. ``faces``:
    :func:`gdem_fracture.report.fracture.face_state` (None: no state, only the displacement)."""
    from gdem_fracture.output.render import render_damage
    from gdem_fracture.report.fracture import face_damage

    pairs = system.topology.pairs
    dmg = face_damage(faces, system, G_c, "energy", precracked=0.0).max(axis=0)
    T = system.n_tets
    tet_d = np.zeros(T)
    np.maximum.at(tet_d, pairs[:, 0], dmg)
    np.maximum.at(tet_d, pairs[:, 1], dmg)
    pts = np.asarray(system.output_reference).T
    cells = system.output_cells
    u, t_state = (faces["u_corners"], faces["time"]) if faces is not None else (None, float(data["time"][-1]))
    snap = _last_snapshot(data["dir"])
    if snap is not None and snap[1].shape == pts.shape and (u is None or snap[0] >= t_state):
        t_state, u = snap
    keep = np.arange(T)
    if window is not None:
        c = pts[cells].mean(axis=1)
        lo, hi = np.asarray(window[0]), np.asarray(window[1])
        keep = np.flatnonzero(np.all((c >= lo) & (c <= hi), axis=1))
    sep = (face_damage(faces, system, G_c, "damage", precracked=0.0) >= 1.0).all(axis=0)
    idx = np.flatnonzero(sep)
    inwin = np.isin(pairs[idx, 0], keep) | np.isin(pairs[idx, 1], keep)
    broken = system.topology.corners[idx[inwin]].reshape(-1, 3) if inwin.any() else None
    render_damage(path_png, pts, cells[keep], u, tet_d[keep], scale=scale,
                  title=title or f"cohesive-face damage at t = {t_state * 1e3:.1f} ms", camera=camera,
                  broken_faces=broken, scalar_title="damage")
    return {"render_time_s": t_state, "render_damage_time_s": faces["time"] if faces is not None else None,
            "render_from": faces["source"] if faces is not None else "no face state",
            "faces_damaged_over_half": int(np.count_nonzero(dmg > 0.5)), "faces_separated": int(idx.size)}


def render_crack_faces_png(system, faces, on_path, path_png, camera="zy", title="") -> dict:
    """crack_faces.png of an adaptive run: the crack plane seen face-on (``camera``: "zy" for the
    ligament plane x = 0 of a notched beam, "xz" for a DCB's mid-plane), in the reference
    configuration, with the body's feature edges: the faces of the crack path (``on_path``,
    (n_faces,) bool) and every face carrying the law, coloured by the law's damage variable
    (``damage_state``, the mean of the face's three node pairs; the pre-crack 1), grey where no
    law was inserted. Uses :func:`gdem_fracture.output.render.render_crack_faces`."""
    from gdem_fracture.output.render import render_crack_faces
    from gdem_fracture.report.fracture import face_damage

    mesh = system.mesh
    live = faces["live"] if faces is not None else np.zeros(0, np.int64)
    draw = np.asarray(on_path, bool).copy()
    draw[live] = True
    has_law = np.zeros(draw.shape, bool)
    has_law[live] = True
    ids = np.flatnonzero(draw)
    D = face_damage(faces, system, 0.0, "damage").mean(axis=0)
    values = np.where(has_law[ids], D[ids], np.nan)
    t = faces["time"] if faces is not None else math.nan
    render_crack_faces(path_png, mesh.points, system.topology.vertices[ids], values, cells=mesh.tets, camera=camera,
                       title=title or f"cohesive faces at t = {t * 1e3:.1f} ms: damage D (grey: not inserted)",
                       scalar_title="damage D")
    return {"crack_faces_drawn": int(ids.size), "crack_faces_with_law": int(has_law[ids].sum()),
            "crack_faces_damage_one": int(np.count_nonzero(values >= 1.0))}
