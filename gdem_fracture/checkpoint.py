"""Checkpoints a killed run can resume from, written atomically.

A checkpoint holds everything needed to continue bit for bit: the validated scenario
document, the time step, the integrator state (u, v, f, time, step), the energy ledger
and stability-guard counters, the bond-law history, and the recorder buffers (so a
results.h5 damaged by the kill is rebuilt). It is written to a temporary file, flushed
and fsync'ed, then renamed over the previous one: a crash mid-write leaves the last good
checkpoint intact.

A run on MPI ranks gathers neither its state nor its bonds' history: each rank writes its own
nodes' u, v, f and the history of the bonds (faces, tets) it owns to
``checkpoint_ranks/step_SSSSSSSSSSSS/rank_RRRR.h5`` (``write_rank_checkpoint``); once every rank
has, rank 0 writes ``checkpoint.h5`` with the rest and the attribute ``state_ranks`` naming that
folder, then removes the older ones. ``read_checkpoint`` puts the pieces back: the same dict as a
one-process checkpoint's.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import h5py
import numpy as np

from gdem_fracture.damping import checkpoint_state, restore_state
from gdem_fracture.errors import InputError

NAME = "checkpoint.h5"
RANKS_FOLDER = "checkpoint_ranks"  # a distributed run's per-rank parts (see the module docstring)
LEDGER_SCALARS = ("kinetic", "tet_strain", "bond", "bond_dissipated", "deleted_dissipated", "released", "contact",
                  "damping", "external_work", "largest", "damping_mass", "damping_local", "damping_stiffness",
                  "damping_kinetic", "inserted", "initial_kinetic")
DAMPING_SCALARS = ("kinetic_ke_last", "kinetic_ke_before", "kinetic_resets")  # gdem_fracture.damping


def write_checkpoint(out: Path, *, scenario, dt: float, stable: dict, integ, k_out: int, buffers: dict,
                     snapshots: list, elapsed: float, mesh_fingerprint: str = "", extra: dict | None = None,
                     state_ranks: str | None = None, n_nodes: int | None = None) -> Path:
    """``extra``: more arrays by path (a distributed run's ``parallel/...``: its ranks' own ledgers
    and the partition), read back into ``data[<first path part>]``. ``state_ranks``: the folder
    (relative to ``out``) of the ranks' parts, which hold the state of the ``n_nodes`` nodes and
    the owned history (``integ``'s state is then empty, its history the rest)."""
    path = Path(out) / NAME
    tmp = path.with_name(NAME + ".tmp")
    s, led = integ.state, integ.ledger
    with h5py.File(tmp, "w") as f:
        if state_ranks is not None:
            f.attrs["state_ranks"] = state_ranks
            f.attrs["n_nodes"] = int(n_nodes)
        f.attrs["scenario_document"] = json.dumps(scenario.document, default=str)
        f.attrs["scenario_source"] = str(scenario.source or "")
        f.attrs["dt"] = dt
        f.attrs["stable"] = json.dumps(stable, default=float)
        f.attrs["k_out"] = k_out
        f.attrs["time"] = s.time
        f.attrs["step"] = s.step
        f.attrs["elapsed"] = elapsed
        f.attrs["snapshots"] = json.dumps(snapshots)
        f.attrs["mesh_fingerprint"] = mesh_fingerprint  # sha256 of the built mesh: resume refuses another mesh
        f["state/u"] = s.u
        f["state/v"] = s.v
        f["state/f"] = s.f
        for name in LEDGER_SCALARS:
            f.attrs[f"ledger_{name}"] = getattr(led, name)
        f["ledger/impulse"] = led.impulse
        f["ledger/momentum"] = led.momentum
        f.attrs["guard_violations"] = integ._violations
        damping = checkpoint_state(integ)  # the last damping forces, kinetic damping's peak tracking
        f["state/f_damping"] = damping["f_damping"]
        for name in DAMPING_SCALARS:
            f.attrs[name] = damping[name]
        f.attrs["guard_last"] = integ._last_violation
        for name, arr in integ.system.history().items():
            f[f"history/{name}"] = arr
        contact = getattr(integ, "_contact", None)
        if contact is not None:  # general contact's pair history (gdem_fracture.contact)
            for name, arr in contact.pair_state().items():
                f[f"contact_pairs/{name}"] = arr
        f["deletions"] = np.array(integ.deletions, dtype=float).reshape(len(integ.deletions), -1) \
            if integ.deletions else np.zeros((0, 0))
        for name, values in buffers.items():
            f[f"buffers/{name}"] = np.asarray(values)
        for name, values in (extra or {}).items():
            f[name] = np.asarray(values)
        f.flush()
        os.fsync(f.id.get_vfd_handle())
    os.replace(tmp, path)
    return path


def read_checkpoint(out: Path) -> dict:
    path = Path(out) / NAME
    if not path.exists():
        raise InputError(f"no checkpoint in {out} (looked for {path})",
                         "resume a folder written by `gdem run` with checkpoints on (output.checkpoint_interval > 0)")
    try:
        with h5py.File(path, "r") as f:
            data = {k: f.attrs[k] for k in f.attrs}
            data["u"], data["v"], data["f"] = f["state/u"][...], f["state/v"][...], f["state/f"][...]
            if "state/f_damping" in f:
                data["f_damping"] = f["state/f_damping"][...]
            data["impulse"], data["momentum"] = f["ledger/impulse"][...], f["ledger/momentum"][...]
            data["history"] = {k: f[f"history/{k}"][...] for k in f["history"]} if "history" in f else {}
            if "contact_pairs" in f:
                data["contact_pairs"] = {k: f[f"contact_pairs/{k}"][...] for k in f["contact_pairs"]}
            data["deletions"] = f["deletions"][...]
            data["buffers"] = {k: f[f"buffers/{k}"][...] for k in f["buffers"]}
            if "parallel" in f:  # written by a distributed run (gdem_fracture.parallel)
                data["parallel"] = {k: f[f"parallel/{k}"][...] for k in f["parallel"]}
    except OSError as exc:
        raise InputError(f"the checkpoint {path} cannot be read ({exc})", "rerun the scenario from the start") from None
    data["scenario_document"] = json.loads(data["scenario_document"])
    data["stable"] = json.loads(data["stable"])
    data["snapshots"] = [tuple(s) for s in json.loads(data["snapshots"])]
    if "state_ranks" in data:  # written by MPI ranks: their parts put back together
        _read_rank_parts(Path(out) / str(data.pop("state_ranks")), int(data.pop("n_nodes")), data)
    return data


def write_rank_checkpoint(folder: Path, rank: int, nodes: np.ndarray, u: np.ndarray, v: np.ndarray, f: np.ndarray,
                          history: dict, f_damping: np.ndarray | None = None) -> Path:
    """Rank ``rank``'s part of a distributed checkpoint: u, v, f (3, m) of its own ``nodes``
    (global numbers), the last local damping forces there (kinds, 3, m) if any, and its own
    ``history`` (``parallel.domain.own_history``: global ids and the values at them), written
    atomically (temporary file, fsync, rename)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"rank_{rank:04d}.h5"
    tmp = path.with_name(path.name + ".tmp")
    with h5py.File(tmp, "w") as h:
        h["nodes"] = np.asarray(nodes, dtype=np.int64)
        h["u"], h["v"], h["f"] = u, v, f
        if f_damping is not None:
            h["f_damping"] = f_damping
        for name, arr in history.items():
            h[f"history/{name}"] = np.asarray(arr)
        h.flush()
        os.fsync(h.id.get_vfd_handle())
    os.replace(tmp, path)
    return path


def merge_history(history: dict, pieces: list[dict]) -> dict:
    """A copy of ``history`` with every rank's owned part written in: per bond (``bonds``) the
    active flag and the law state, per tet (``tets``) the bond and contact coefficients, per face
    (``faces``, the adaptive mode) the law state (each bond, tet, face once)."""
    h = {k: np.array(v, copy=True) for k, v in history.items()}
    for p in pieces:
        if not p:
            continue
        if "faces" in p:
            h["law_state"][:, :, p["faces"]] = p["law_state"]
            continue
        h["active"][p["bonds"]] = p["active"]
        h["bond_coef"][:, p["tets"]] = p["bond_coef"]
        if "law_state" in p:
            h["law_state"][:, :, p["bonds"]] = p["law_state"]
        if "contact" in p:
            h["contact"][:, p["tets"]] = p["contact"]
    return h


def _read_rank_parts(folder: Path, n_nodes: int, data: dict) -> None:
    files = sorted(folder.glob("rank_*.h5"))
    if not files:
        raise InputError(f"the checkpoint's per-rank parts are missing (looked in {folder})",
                         "rerun the scenario from the start")
    state = {k: np.zeros((3, n_nodes)) for k in ("u", "v", "f")}
    kinds = data["f_damping"].shape[0] if "f_damping" in data else 0
    state["f_damping"] = np.zeros((kinds, 3, n_nodes))
    pieces = []
    for path in files:
        with h5py.File(path, "r") as h:
            nodes = h["nodes"][...]
            for k in ("u", "v", "f"):
                state[k][:, nodes] = h[k][...]
            if kinds:
                state["f_damping"][:, :, nodes] = h["f_damping"][...]
            pieces.append({k: h[f"history/{k}"][...] for k in h["history"]} if "history" in h else {})
    data.update(state)
    data["history"] = merge_history(data["history"], pieces)


def restore(integ, data: dict) -> None:
    """Put a checkpoint's state into a freshly built integrator."""
    s, led = integ.state, integ.ledger
    integ.system.restore_history(data["history"])
    if getattr(integ, "_contact", None) is not None:  # general contact: the free surface of the restored bonds
        integ._contact.surface_changed()
        if "contact_pairs" in data:  # and the pairs in place then
            integ._contact.set_pair_state(data["contact_pairs"])
    if data["u"].shape != s.u.shape:  # an adaptive system whose nodes split before the checkpoint
        s.u, s.v, s.f = (np.ascontiguousarray(data[k], dtype=np.float64) for k in ("u", "v", "f"))
        integ.inv_m = 1.0 / integ.system.mass
        integ.counted_mass = integ.system.mass
    else:
        s.u[...] = data["u"]
        s.v[...] = data["v"]
        s.f[...] = data["f"]
    s.time = float(data["time"])
    s.step = int(data["step"])
    for name in LEDGER_SCALARS:
        setattr(led, name, float(data.get(f"ledger_{name}", 0.0)))
    led.impulse = np.array(data["impulse"])
    led.momentum = np.array(data["momentum"])
    integ._violations = int(data["guard_violations"])
    integ._last_violation = float(data["guard_last"])
    integ.deletions = [tuple(row) for row in data["deletions"]]
    restore_state(integ, data)
    for k, tr in enumerate(integ.tractions):  # the loads' values at the checkpoint time
        integ._amp[k] = float(tr.time_function(np.array([s.time]))[0])
