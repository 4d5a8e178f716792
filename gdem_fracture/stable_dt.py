"""Stable time step of central differences: dt <= 2 / omega_max of M^-1 K.

Two estimates, both from the tets *and* the bonds:

* a Gershgorin bound (safe: omega_max^2 <= max_i sum_j |K_ij| / m_i);
* Lanczos (ARPACK) on M^-1/2 K M^-1/2 with a matrix-free product through the
  compiled force kernel linearised at the reference state (small strain, the
  law's elastic stiffness) -- this is omega_max itself, to the solver tolerance.

The step used is ``safety_factor * 2 / omega_max``; the report names the tet (and
whether its bonds or its interior dominate) where the highest mode lives.

:func:`mass_scaling` adds nodal mass where a node would hold the step below a target; nodes on
faces in compression-only contact from the start (an unbonded pre-crack) get the extra margin
that a switching stiffness needs near the stability limit (see its docstring).
"""
from __future__ import annotations

import hashlib
from dataclasses import asdict, dataclass

import numpy as np
import scipy.sparse.linalg as sla

import constitutive
from gdem_fracture.kernels.codegen import bond_kernel_module
from gdem_fracture.materials import tet_forces


@dataclass
class StableStep:
    dt_stable: float  # 2 / omega_max (s)
    omega_max: float  # rad/s
    method: str  # "lanczos" or "gershgorin"
    dt_gershgorin: float  # the safe bound (s), <= dt_stable
    limiting_tet: int
    limiting_part: str  # "bonds" or "tet interior"
    limiting_node: int
    # with local / stiffness-proportional damping (gdem_fracture.damping.damped_stable_step): the
    # limits above are the damped ones, shortened from 2 / omega_max = dt_undamped
    dt_undamped: float | None = None
    local_damping: float = 0.0
    stiffness_damping: float = 0.0
    damping_ratio_max: float = 0.0  # xi of the highest mode, beta omega_max sqrt(1 + c) / 2

    def as_dict(self) -> dict:
        return asdict(self)

    def describe(self) -> str:
        text = (
            f"dt_stable = {self.dt_stable:.4g} s ({self.method}; Gershgorin bound {self.dt_gershgorin:.4g} s), "
            f"set by the {self.limiting_part} of tet {self.limiting_tet}"
        )
        if self.dt_undamped is not None:
            kinds = [f"local damping c = {self.local_damping:g}"] if self.local_damping else []
            if self.stiffness_damping:
                kinds.append(f"stiffness damping beta = {self.stiffness_damping:.3g} s, xi = "
                             f"{self.damping_ratio_max:.3g} at omega_max")
            text += f", reduced from 2/omega_max = {self.dt_undamped:.4g} s by " + " and ".join(kinds)
        return text


def _tet_row_sums(system):
    """(3, 4T) Gershgorin row sums sum_j |K_ij| of the element stiffness, per node and dof (each
    tet with its material)."""
    from gdem_fracture.linear_stiffness import tet_stiffness

    T = system.geometry.volume.shape[0]
    out = np.empty((3, 4 * T))
    chunk = 50_000
    for s in range(0, T, chunk):
        e = min(T, s + chunk)
        rows = np.abs(tet_stiffness(system, s, e)).sum(axis=2).reshape(e - s, 4, 3)
        for a in range(4):  # exploded node a*T + t
            out[:, a * T + s: a * T + e] = rows[:, a, :].T
    return out


def _shared_row_sums(system, tet_rows):
    """Sum exploded element row sums onto shared nodes (continuum) or keep them (particles)."""
    if system.kind == "particles":
        return tet_rows
    out = np.zeros((3, system.n_nodes))  # continuum, adaptive: node_of maps corners to nodes
    for d in range(3):
        out[d] = np.bincount(system.node_of, weights=tet_rows[d], minlength=system.n_nodes)
    return out


def _bond_row_sums(system):
    """(N,) Gershgorin row sums of the bonds per exploded node: 2 K A / 3 per bonded face. An
    adaptive system: its contact penalty on every face that may crack, 2 k_c A / 3 per face and
    vertex node on each side (inserted extrinsic faces add no elastic stiffness; their contact
    does). Both sides: a pair's block k [[1, -1], [-1, 1]] has the rows 2k of either node, and the
    lighter of the two sets the bound (a vertex not yet split counts twice, which is safe)."""
    rows = np.zeros(system.n_nodes)
    if system.kind == "adaptive":
        k = system.contact_stiffness
        if k > 0.0:
            on = (system.candidate != 0) | (system.cracked != 0)
            contrib = np.repeat(2.0 * k * system.face_area[on] / 3.0, 3)
            for side in (0, 1):
                nodes = system.node_of[system.topology.corners[on, side, :].ravel()]
                np.add.at(rows, nodes, contrib)
        return rows
    if system.kind != "particles" or system.n_bonds == 0:
        return rows
    k = system.elastic_bond_stiffness()
    b = system.assembly.bonds
    contrib = np.repeat(2.0 * k * b.area / 3.0, 3)
    np.add.at(rows, b.nodes[:, 0, :].ravel(), contrib)
    np.add.at(rows, b.nodes[:, 1, :].ravel(), contrib)
    return rows


def _general_contact_rows(system) -> np.ndarray:
    """(N,) Gershgorin rows of general contact ([contact], gdem_fracture.contact): 2 k_c A_node per
    node that is or may become a surface node; zeros without it."""
    gc = getattr(system, "general_contact", None)
    return gc.row_sums() if gc is not None else np.zeros(system.n_nodes)


def _stiffness_product(system):
    """v (3, N) -> K v through the compiled kernel, linearised (small strain, elastic bonds)."""
    if system.kind in ("continuum", "adaptive"):
        # adaptive: the tets only (the faces' bound is added apart; evaluating their law at the
        # Lanczos vectors would also advance its state: an intrinsic face would be broken)
        forces = system.tet_forces if system.kind == "adaptive" else system.forces

        def apply(v, out):
            cor = system.corotational
            system.corotational = False
            try:
                forces(v, out)
            finally:
                system.corotational = cor
            np.negative(out, out=out)
        return apply
    linear = bond_kernel_module(constitutive.get_law("linear_elastic")).bond_forces
    ft = system.assembly.face_table
    params = np.array([system.elastic_bond_stiffness()])
    dummy = np.zeros((0, 3, 1))
    no_energy = np.zeros((4, 0))
    no_contact = np.zeros((4, 0))
    no_field = np.zeros((0, 1))
    # every bond of the mesh (also those deleted so far: a safe bound), isotropic, elastic
    coef = np.zeros_like(ft.coef)
    b = system.assembly.bonds
    coef[b.faces[:, 0], b.tets[:, 0]] = b.area / 12.0
    coef[b.faces[:, 1], b.tets[:, 1]] = -b.area / 12.0

    no_tet_energy = np.zeros(0)

    def apply(v, out):
        tet_forces(system, v, out, False, no_tet_energy)
        linear(system.reference, v, out, coef, ft.own, ft.partner, ft.bond, no_contact, 0.0, params, no_field,
               dummy, dummy, no_energy)
        np.negative(out, out=out)
    return apply


def _memo_key(system, tol, use_lanczos):
    """What the estimate depends on beyond the (fixed) mesh: the masses, the moduli, the bond stiffness."""
    kb = (system.elastic_bond_stiffness() if system.kind == "particles" else
          getattr(system, "contact_stiffness", 0.0))
    digest = hashlib.blake2b(np.ascontiguousarray(system.mass).view(np.uint8), digest_size=16).hexdigest()
    kc = float(getattr(getattr(system, "general_contact", None), "penalty", 0.0))
    tm = getattr(system, "tet_material", None)
    moduli = "" if tm is None or tm.uniform else hashlib.blake2b(
        np.ascontiguousarray(np.concatenate([tm.lam, tm.mu])).view(np.uint8), digest_size=16).hexdigest()
    return (float(tol), bool(use_lanczos), system.n_nodes, float(system.lam), float(system.mu), float(kb), digest, kc,
            moduli)


def stable_time_step(system, tol: float = 1e-5, use_lanczos: bool = True) -> StableStep:
    """Estimate the central-difference stability limit of ``system``.

    The last estimate is kept on the system and returned again while the masses and stiffnesses
    are unchanged (mass scaling checks the step it leads to; the run then asks for the same one)."""
    key = _memo_key(system, tol, use_lanczos)
    memo = getattr(system, "_stable_step_memo", None)
    if memo is not None and memo[0] == key:
        return StableStep(**memo[1].as_dict())
    result = _stable_time_step(system, tol, use_lanczos)
    try:
        system._stable_step_memo = (key, result)
    except AttributeError:  # a system type that takes no new attributes: no memo
        pass
    return StableStep(**result.as_dict())


def _stable_time_step(system, tol: float, use_lanczos: bool) -> StableStep:
    m = system.mass
    tet_rows = _shared_row_sums(system, _tet_row_sums(system))
    bond_rows = _bond_row_sums(system)
    gc_rows = _general_contact_rows(system)
    gersh = (tet_rows + (bond_rows + gc_rows)[None, :]).max(axis=0) / m
    w2_bound = float(gersh.max())
    node_g = int(np.argmax(gersh))

    w2 = w2_bound
    method = "gershgorin"
    node = node_g
    if use_lanczos:
        apply = _stiffness_product(system)
        n = system.n_nodes
        s = 1.0 / np.sqrt(m)
        buf_in = np.zeros((3, n))
        buf_out = np.zeros((3, n))

        def matvec(x):
            buf_in[:] = x.reshape(3, n) * s
            apply(buf_in, buf_out)
            return (buf_out * s).ravel()

        op = sla.LinearOperator((3 * n, 3 * n), matvec=matvec, dtype=np.float64)
        rng = np.random.default_rng(12345)
        try:
            vals, vecs = sla.eigsh(op, k=1, which="LA", tol=tol, v0=rng.standard_normal(3 * n),
                                   ncv=min(3 * n - 1, 40), maxiter=5000)
            w2 = float(vals[0]) * (1.0 + 10 * tol)
            method = "lanczos"
            amp = (vecs[:, 0].reshape(3, n) ** 2).sum(axis=0)
            node = int(np.argmax(amp))
            if system.kind == "adaptive" and bond_rows.any():  # + the contacts' bound (Weyl: both are PSD)
                w2 += float((bond_rows / m).max())
            if gc_rows.any():  # + general contact's bound (Weyl, as the adaptive contacts)
                w2 += float((gc_rows / m).max())
        except sla.ArpackNoConvergence:
            pass  # keep the safe Gershgorin bound
    w = np.sqrt(w2)
    if system.kind == "particles":
        tet = node % system.n_tets
        part = "bonds" if bond_rows[node] > tet_rows[:, node].max() else "tet interior"
    else:
        tets_of = (np.unique(np.nonzero(system.node_of == node)[0] % system.n_tets) if system.kind == "adaptive"
                   else np.nonzero((system.mesh.tets == node).any(axis=1))[0])  # (adaptive: nodes split)
        tet = int(tets_of[np.argmin(system.geometry.volume[tets_of])]) if tets_of.size else -1
        part = "tet interior"
    return StableStep(
        dt_stable=2.0 / w,
        omega_max=w,
        method=method,
        dt_gershgorin=2.0 / np.sqrt(w2_bound),
        limiting_tet=int(tet),
        limiting_part=part,
        limiting_node=node,
    )


# largest relative jump of the step's conserved energy that a contact switching on or off may
# cause on a node (see mass_scaling). A scaled steel DCB with an unbonded pre-crack (issue 17's
# kind) grew at rho = 0.65 on its crack-face nodes and was stable at 0.40; 0.25 keeps a margin
CONTACT_KICK_MAX = 0.25


def _contact_rows(system) -> np.ndarray:
    """(N,) Gershgorin row sums of the contacts acting from the start (unbonded faces with contact
    on): 2 k_c A / 3 per such face of a node, as ``_bond_row_sums`` counts a bond; 0 elsewhere."""
    rows = np.zeros(system.n_nodes)
    contact = getattr(system, "contact", None)
    if system.kind != "particles" or contact is None or contact.shape[1] == 0 or not np.any(contact):
        return rows
    own = system.assembly.face_table.own
    T = system.n_tets
    fa, t = np.nonzero(contact)
    w = 2.0 * system.contact_stiffness * 4.0 * np.abs(contact[fa, t])  # 4 |coef| = A / 3
    for i in range(3):
        np.add.at(rows, own[3 * fa + i, t].astype(np.int64) * T + t, w)
    return rows


def mass_scaling(system, dt_target: float, safety_factor: float) -> dict:
    """Add nodal mass (in place) where needed so that safety_factor x dt_stable >= dt_target.

    Selective: a node gets mass only when its own per-node Gershgorin bound
    omega_i^2 <= row_i / m_i (safe; row_i = sum_j |K_ij| of its tets and bonds) is below the
    target: then m_i = row_i (dt_target / safety_factor)^2 / 4. On a uniform mesh asked for a
    step above its limit that is nearly every node; ``nodes_scaled_fraction`` says how many.

    Nodes on faces in compression-only contact from the start (an unbonded pre-crack with
    [failure] contact on) need more: the faces sit at zero gap and the contact switches on and
    off at the mesh's highest frequencies. Central differences conserve
    1/2 v (M - dt^2 K / 4) v + 1/2 u K u for a fixed K; a switch of the contact's share c of a
    node's stiffness changes it by rho = c s / (1 - s) relative, s = dt^2 row_i / (4 m_i). At the
    limit (s -> safety^2 = 0.81 where every node is scaled to it) rho exceeds 1 and the switching
    pumps energy in: the DCB of issue 17 went unstable before any bond softened. Those nodes get
    m_i >= dt^2 (row_i + contact_row_i / CONTACT_KICK_MAX) / 4 (rho <= CONTACT_KICK_MAX) at the
    step the run will take: the step the scaled masses allow (Lanczos, memoised for the run) is
    checked and the contact nodes re-scaled for it. Faces of bonds deleted later are not given
    this margin (they open past the critical opening before their contact can act). The margin
    applies whenever mass scaling is asked for, also where the target itself needs no mass.

    Returns dt_target, the added mass (kg) and its fraction of the physical mass, nodes_scaled
    (and its fraction of all nodes), the contact nodes and how many of them got mass, and the
    step the contact margin was set for (None without contact nodes).
    """
    tet_rows = _shared_row_sums(system, _tet_row_sums(system))
    rows = (tet_rows + (_bond_row_sums(system) + _general_contact_rows(system))[None, :]).max(axis=0)
    needed = rows * (dt_target / safety_factor) ** 2 / 4.0
    m0 = system.mass.copy()
    scaled = np.maximum(m0, needed)
    system.mass[:] = scaled
    crow = _contact_rows(system)
    contact = crow > 0.0
    dt_contact = None
    if contact.any():
        # the step the run takes is safety x the Lanczos limit of the scaled masses, >= dt_target;
        # extra mass on the contact nodes only lowers the frequencies (lengthens that step), so
        # set their margin a little above it and check
        dt_contact = float(max(dt_target, safety_factor * stable_time_step(system, tol=1e-3).dt_stable) * 1.02)
        for _ in range(3):
            need_c = dt_contact ** 2 * (rows + crow / CONTACT_KICK_MAX) / 4.0
            system.mass[:] = np.where(contact, np.maximum(scaled, need_c), scaled)
            dt_run = safety_factor * stable_time_step(system).dt_stable
            if dt_run <= dt_contact:
                break
            dt_contact = float(dt_run * 1.02)
    if hasattr(system, "rescale_masses"):  # adaptive: the corner masses follow (nodes split later)
        system.rescale_masses(m0)
    grew = system.mass > m0
    added = float(system.mass.sum() - m0.sum())
    n = int(system.n_nodes)
    return {"dt_target": dt_target, "added_mass_kg": added, "added_fraction": added / float(m0.sum()),
            "nodes_scaled": int(np.count_nonzero(grew)), "nodes_scaled_fraction": float(np.count_nonzero(grew)) / n,
            "n_nodes": n, "contact_nodes": int(np.count_nonzero(contact)),
            "contact_nodes_scaled": int(np.count_nonzero(grew & contact)), "dt_contact": dt_contact,
            "contact_kick_max": CONTACT_KICK_MAX}
