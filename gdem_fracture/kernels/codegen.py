"""Generate the bond kernels of a traction-separation law, at compiled speed.

A law is a pure scalar function (see ``constitutive.law``). The kernels that loop over
tets and their bonds are generated as Python source for that law (and for the failure
criterion composed with it, if any), written as a module to a cache folder and
imported: numba inlines the law into the loop, and its on-disk cache is hit by the
next process (a kernel built by a closure would recompile in every process). The file
name carries a hash of the source, of the engine kernels it inlines and of the law's
and criterion's code, so any change produces a fresh kernel.

Every bond loop is generated from the law's declaration: the per-side kernel
``bond_forces``, the each-bond-once kernel with the failure check fused
(``bond_forces_fused``), the failure check ``check_failure``, and for a law each tet can
evaluate on its own side (``per_tet_obstacles`` finds nothing: frame-free, no history, no
per-bond fields) with neither failure nor contact the branch-free ``bond_forces_fast``
and the fused step's kernels (``fused_kernel_module``; both from ``slot_codegen``).
``law_module`` generates and imports any module of law-dependent kernels: a new kernel
is one function producing its source.

What a scene does not need is not generated: a law without history gets no state
traffic, a scene without failure gets no contact stage and no failure kernel.
"""
from __future__ import annotations

import dis
import hashlib
import inspect
import os
from dataclasses import dataclass
from pathlib import Path

from constitutive.law import TractionSeparationLaw
from gdem_fracture.kernels import slot_codegen
from gdem_fracture.kernels.law_import import import_module_from_file

GENERATOR_VERSION = "8"


@dataclass(frozen=True)
class KernelSpec:
    """What the generated kernels are specialised for."""

    law: TractionSeparationLaw
    field_parameters: tuple[str, ...] = ()  # law parameters given per bond (arrays)
    criterion: object | None = None  # constitutive.failure.FailureCriterion
    fail_when_any: bool = False  # bond fails when one integration point fails (else all three)
    contact: bool = False  # compression-only contact on the faces of deleted bonds


def per_tet_obstacles(law: TractionSeparationLaw, field_parameters=()) -> list[str]:
    """The declared properties that keep each tet from evaluating its own side of its bonds (the
    loop of ``bond_forces_fast`` and of the fused step), as reasons; none: it can. Each side then
    evaluates the law in global axes on its own opening (partner - own), which needs a law that
    is frame-free (t_i = g(|opening|) opening_i, so the other side's traction is the negative),
    has no history (a state per bond, not per side) and takes no per-bond parameter field."""
    return [why for cond, why in (
        (bool(field_parameters), "per-bond parameter fields"),
        (bool(law.state), "the law has history (state variables)"),
        (not law.frame_free, "the law needs the bond frame (it is not declared frame_free)")) if cond]


def _fn_ref(fn) -> tuple[str, str | None, str]:
    module = inspect.getmodule(fn)
    return fn.__module__, getattr(module, "__file__", None), fn.__qualname__


def _arguments_read(fn) -> set[str]:
    """Names of ``fn``'s arguments that its code ever reads (conservative: all, if unsure)."""
    code = getattr(fn, "__code__", None)
    names = set(inspect.signature(fn).parameters) if code is None else set(code.co_varnames[:code.co_argcount])
    if code is None or code.co_cellvars or code.co_flags & (inspect.CO_VARARGS | inspect.CO_VARKEYWORDS):
        return names
    read = set()
    for ins in dis.get_instructions(code):
        if ins.opname.startswith("LOAD_FAST") or ins.opname in ("LOAD_CLOSURE", "LOAD_DEREF"):
            vals = ins.argval if isinstance(ins.argval, tuple) else (ins.argval,)
            read.update(v for v in vals if isinstance(v, str))
        elif ins.opname in ("LOAD_NAME", "LOAD_LOCALS"):
            return names
    return names & read


def _indent(lines, n):
    pad = " " * n
    return "\n".join(pad + line if line else "" for line in lines)


def _under(lines, n=4):
    """``lines`` indented by n more spaces (a block under an if or a loop)."""
    pad = " " * n
    return [pad + line if line else "" for line in lines]


Q, P = ("q0", "q1", "q2"), ("p0", "p1", "p2")  # a face's own nodes and their partners
INFO = "info[b, 0] = dis; info[b, 1] = rec; info[b, 2] = mdn; info[b, 3] = mds"
TET_LOOP = ["for t in nb.prange(T):", "    e_rec = 0.0", "    e_dis = 0.0", "    e_con = 0.0",
            "    for fa in range(4):", "        c = coef[fa, t]", "        if c != 0.0:"]
TET_ENERGIES = ["    if want_energy:", "        energy[1, t] = e_rec", "        energy[2, t] = e_dis",
                "        energy[3, t] = e_con"]


class _Gen:
    def __init__(self, spec: KernelSpec):
        self.spec = spec
        self.law = spec.law
        self.np = len(self.law.parameters)
        self.ns = len(self.law.state)
        self.field_index = {name: j for j, name in enumerate(spec.field_parameters)}
        self.lumped = self.law.quadrature == "lumped"
        self.damage_index = self.law.state_names.index(self.law.damage_state) if self.law.damage_state else -1

    # ---------------------------------------------------------------- pieces
    def header(self, functions=()) -> str:
        """The generated module's head: numba, and the law's traction as ``law`` (its energy as
        ``law_energy``, the criterion as ``criterion``, and ``functions``: more (name, function)
        pairs, e.g. an extrinsic law's effective traction), each jitted to be inlined."""
        law, crit = self.law, self.spec.criterion
        lines = [f"# Generated by gdem_fracture.kernels.codegen (v{GENERATOR_VERSION}) for bond law '{law.name}'"
                 + (f" with failure criterion '{crit.name}'" if crit else "") + ".",
                 "# Do not edit: rewritten whenever the law or the engine kernels change (the name carries a hash).",
                 "import numba as nb", "", "from gdem_fracture.kernels.law_import import import_law_function", ""]
        for name, fn in self.inlined(functions):
            m, f, q = _fn_ref(fn)
            lines.append(f"{name} = nb.njit(inline='always', cache=True)(import_law_function({m!r}, {f!r}, {q!r}))")
        return "\n".join(lines)

    def inlined(self, functions=()):
        """(name, function) of what the header inlines: the law, its energy, the criterion, ``functions``."""
        crit = self.spec.criterion
        named = (("law", self.law.traction), ("law_energy", self.law.energy),
                 ("criterion", crit.failed if crit is not None else None)) + tuple(functions)
        return [(name, fn) for name, fn in named if fn is not None]

    def param_unpack_scalar(self):
        out = []
        for j, p in enumerate(self.law.parameters):
            if p.name not in self.field_index:
                out.append(f"lp{j} = params[{j}]")
        return out or ["pass"]

    def param_unpack_field(self):
        return [f"lp{j} = pfield[{self.field_index[p.name]}, b]"
                for j, p in enumerate(self.law.parameters) if p.name in self.field_index]

    def criterion_unpack(self):
        return [f"c{j} = crit_params[{j}]" for j in range(len(self.spec.criterion.parameters))]

    def law_args(self, opening: str, i: int, state_array: str):
        args = [opening] + [f"lp{j}" for j in range(self.np)] + [f"{state_array}[{j}, {i}, b]" for j in range(self.ns)]
        return ", ".join(args)

    @staticmethod
    def frame(q, p):
        """Bond frame from the mid-surface of the two faces: pairs (q[i], p[i]) in owner order."""
        mid = [f"X[{k}, {q[i]}] + 0.5 * (u[{k}, {q[i]}] + u[{k}, {p[i]}])" for i in range(3) for k in range(3)]
        return [f"mx0 = {mid[0]}", f"my0 = {mid[1]}", f"mz0 = {mid[2]}"] + [
            f"e{c}{i} = {mid[3 * i + k]} - m{c}0" for i in (1, 2) for k, c in enumerate("xyz")] + [
            "nx = ey1 * ez2 - ez1 * ey2",
            "ny = ez1 * ex2 - ex1 * ez2",
            "nz = ex1 * ey2 - ey1 * ex2",
            "inv = 1.0 / (nx * nx + ny * ny + nz * nz) ** 0.5",
            "nx *= inv; ny *= inv; nz *= inv",
            "inv = 1.0 / (ex1 * ex1 + ey1 * ey1 + ez1 * ez1) ** 0.5",
            "ax = ex1 * inv; ay = ey1 * inv; az = ez1 * inv",
            "bx = ny * az - nz * ay",
            "by = nz * ax - nx * az",
            "bz = nx * ay - ny * ax",
        ]

    @staticmethod
    def opening(i: int, sign: str = ""):
        """Opening dx{i}, dy{i}, dz{i} of pair i: partner p{i} minus own q{i} (``sign``: e.g. "sgn * ")."""
        diff = [f"u[{k}, p{i}] - u[{k}, q{i}]" for k in range(3)]
        return [f"d{c}{i} = {sign}({d})" if sign else f"d{c}{i} = {d}" for c, d in zip("xyz", diff)]

    @staticmethod
    def local_opening(i: int):
        """The opening of pair i in the bond frame: dn{i}, d1{i}, d2{i}."""
        return [f"d{n}{i} = dx{i} * {a}x + dy{i} * {a}y + dz{i} * {a}z" for n, a in (("n", "n"), ("1", "a"), ("2", "b"))]

    @staticmethod
    def face_pairs():
        """Own nodes q0..q2 and partners p0..p2 of face fa of tet t, from the face table (node a*T + t)."""
        return ["k = 3 * fa"] + [f"q{i} = own[{k}, t] * T + t; p{i} = partner[{k}, t]"
                                 for i, k in enumerate(("k", "k + 1", "k + 2"))]

    @staticmethod
    def bond_pairs():
        """Own nodes q0..q2 and partners p0..p2 of bond b (owner order)."""
        return [f"q{i} = bnodes[b, 0, {i}]; p{i} = bnodes[b, 1, {i}]" for i in range(3)]

    def evaluate(self, i: int, state_array: str, local_always: bool = False):
        """Law at pair i: openings dx{i}.. (owner convention) -> global tractions tx{i}.. and r{i}."""
        law = self.law
        global_call = [f"r{i} = law({self.law_args(f'dx{i}, dy{i}, dz{i}', i, state_array)})",
                       f"tx{i} = r{i}[0]; ty{i} = r{i}[1]; tz{i} = r{i}[2]"]
        if law.frame_free and not local_always:
            return global_call
        out = self.local_opening(i)
        if law.frame_free:  # evaluated in global axes, traction projected on the frame afterwards
            out += global_call
            out += [f"t{n}{i} = tx{i} * {a}x + ty{i} * {a}y + tz{i} * {a}z" for n, a in (("n", "n"), ("1", "a"), ("2", "b"))]
        else:
            out.append(f"r{i} = law({self.law_args(f'dn{i}, d1{i}, d2{i}', i, state_array)})")
            out.append(f"tn{i} = r{i}[0]; t1{i} = r{i}[1]; t2{i} = r{i}[2]")
            out += [f"t{c}{i} = tn{i} * n{c} + t1{i} * a{c} + t2{i} * b{c}" for c in "xyz"]
        return out

    def energy_args(self, i: int):
        """Arguments of energy() at pair i: opening as the law saw it, and the new state."""
        opening = f"dx{i}, dy{i}, dz{i}" if self.law.frame_free else f"dn{i}, d1{i}, d2{i}"
        args = [opening] + [f"lp{j}" for j in range(self.np)] + [f"r{i}[{3 + j}]" for j in range(self.ns)]
        return ", ".join(args)

    def energy_lines(self):
        """en{i} = (recoverable, dissipated) per unit area at pair i, from the law's energy()."""
        return [f"en{i} = law_energy({self.energy_args(i)})" for i in range(3)]

    @staticmethod
    def elastic_energy():
        """Energy of an elastic law (no energy()): 1/2 F . opening, half counted by each side."""
        return "e_rec += 0.25 * sgn * (" + " + ".join(
            f"gx{i} * dx{i} + gy{i} * dy{i} + gz{i} * dz{i}" for i in range(3)) + ")"

    def face_forces(self):
        """The face's nodal forces gx{i}.. from its tractions tx{i}.. (consistent or lumped, coefficient c),
        added to f at its own nodes."""
        if self.lumped:
            out = ["w = 4.0 * c"] + [f"gx{i} = w * tx{i}; gy{i} = w * ty{i}; gz{i} = w * tz{i}" for i in range(3)]
        else:
            out = ["sx = tx0 + tx1 + tx2; sy = ty0 + ty1 + ty2; sz = tz0 + tz1 + tz2"] + [
                f"gx{i} = c * (sx + tx{i}); gy{i} = c * (sy + ty{i}); gz{i} = c * (sz + tz{i})" for i in range(3)]
        return out + [f"f[0, q{i}] += gx{i}; f[1, q{i}] += gy{i}; f[2, q{i}] += gz{i}" for i in range(3)]

    def per_tet(self, face):
        """The loop over the tets and their bonded faces (``face``: the lines of one face, coefficient
        c), then the tet's contacts and its energies."""
        body = TET_LOOP + _under(face, 12)
        if self.spec.contact:
            body += self.contact_lines()
        return body + TET_ENERGIES

    # ---------------------------------------------------------------- kernels
    def bond_forces(self):
        L = []
        L.append("@nb.njit(parallel=True, cache=True, error_model='numpy')")
        L.append("def bond_forces(X, u, f, coef, own, partner, bond, contact, contact_k, params, pfield,")
        L.append("                state_old, state_new, energy):")
        L.append('    """Adds each tet\'s side of its bonds (and contacts) to f; no scatter, no races.')
        L.append("")
        L.append("    Node a of tet t is a*T + t. energy (4, T) when wanted, else (4, 0): rows 1-3")
        L.append('    receive bond recoverable, bond dissipated (owner side counts each bond), contact."""')
        body = self.param_unpack_scalar() + ["T = coef.shape[1]", "want_energy = energy.shape[1] == T"]
        face = ["b = bond[fa, t]", "owner = c > 0.0", "sgn = 1.0 if owner else -1.0"] + self.face_pairs()
        face += self.param_unpack_field()
        if not self.law.frame_free:
            face += self.frame(Q, P)
        for i in range(3):
            face += self.opening(i, "sgn * ")
            face += self.evaluate(i, "state_old")
            if self.ns:
                face.append("if owner:")
                face += [f"    state_new[{j}, {i}, b] = r{i}[{3 + j}]" for j in range(self.ns)]
        face += self.face_forces()
        face.append("if want_energy:")
        if self.law.energy is None:
            face.append("    " + self.elastic_energy())
        else:
            face += ["    if owner:", "        w3 = 4.0 * c"] + _under(self.energy_lines(), 8)
            face.append("        e_rec += w3 * (en0[0] + en1[0] + en2[0])")
            face.append("        e_dis += w3 * (en0[1] + en1[1] + en2[1])")
        L.append(_indent(body + self.per_tet(face), 4))
        return "\n".join(L)

    def contact_lines(self) -> list[str]:
        """Compression-only contact on the faces of deleted (or unbonded) bonds, per tet (both kernels)."""
        body = [
            "    for fa in range(4):",
            "        cc = contact[fa, t]",
            "        if cc != 0.0:",
        ]
        con = ["sgn = 1.0 if cc > 0.0 else -1.0"] + self.face_pairs()
        con += self.frame(Q, P)
        con.append("w = 4.0 * cc")
        con.append("sx = 0.0; sy = 0.0; sz = 0.0")
        for i in range(3):
            con += [
                f"dn{i} = sgn * ((u[0, p{i}] - u[0, q{i}]) * nx + (u[1, p{i}] - u[1, q{i}]) * ny"
                f" + (u[2, p{i}] - u[2, q{i}]) * nz)",
                f"if dn{i} < 0.0:",
                f"    tn = contact_k * dn{i}",
                "    f[0, q%d] += w * tn * nx; f[1, q%d] += w * tn * ny; f[2, q%d] += w * tn * nz" % (i, i, i),
                f"    sx += w * tn * (u[0, p{i}] - u[0, q{i}]); sy += w * tn * (u[1, p{i}] - u[1, q{i}]);"
                f" sz += w * tn * (u[2, p{i}] - u[2, q{i}])",
                "    if want_energy and cc > 0.0:",
                f"        e_con += 4.0 * cc * 0.5 * contact_k * dn{i} * dn{i}",
            ]
        # the energy's gradient through the normal: with s = sum_i w k_c dn_i d_i, d(s . n)/dm_k of the
        # mid-surface triangle (w = (s - (s.n) n) / |c|, c = e1 x e2: e2 x w at m1, w x e1 at m2, minus
        # both at m0), half of it on the own node of each mid-surface vertex. Without it the pairs'
        # forces along n at tangentially offset nodes make a couple: energy and angular momentum drift
        # when fragments slide and turn while their faces touch.
        con += [
            "if sx != 0.0 or sy != 0.0 or sz != 0.0:",
            "    sn = sx * nx + sy * ny + sz * nz",
            "    cxn = ey1 * ez2 - ez1 * ey2; cyn = ez1 * ex2 - ex1 * ez2; czn = ex1 * ey2 - ey1 * ex2",
            "    ic = 1.0 / (cxn * cxn + cyn * cyn + czn * czn) ** 0.5",
            "    wx = (sx - sn * nx) * ic; wy = (sy - sn * ny) * ic; wz = (sz - sn * nz) * ic",
            "    g1x = ey2 * wz - ez2 * wy; g1y = ez2 * wx - ex2 * wz; g1z = ex2 * wy - ey2 * wx",
            "    g2x = wy * ez1 - wz * ey1; g2y = wz * ex1 - wx * ez1; g2z = wx * ey1 - wy * ex1",
            "    f[0, q1] -= 0.5 * g1x; f[1, q1] -= 0.5 * g1y; f[2, q1] -= 0.5 * g1z",
            "    f[0, q2] -= 0.5 * g2x; f[1, q2] -= 0.5 * g2y; f[2, q2] -= 0.5 * g2z",
            "    f[0, q0] += 0.5 * (g1x + g2x); f[1, q0] += 0.5 * (g1y + g2y); f[2, q0] += 0.5 * (g1z + g2z)",
        ]
        return body + _under(con, 12)

    # ---------------------------------------------------------------- failure
    def criterion_needs_law(self) -> bool:
        """Does the criterion read the tractions or the dissipated energy (else only opening and damage)?"""
        fn = self.spec.criterion.failed
        args = list(inspect.signature(fn).parameters)
        read = _arguments_read(fn)
        return any(a in read for a in args[3:6] + args[7:8])

    def verdict(self, i: int, state_array: str, tractions: str, dissipated: str) -> str:
        """v{i} = the criterion at pair i (local opening dn{i}, d1{i}, d2{i}, damage from ``state_array``)."""
        damage = f"{state_array}[{self.damage_index}, {i}, b]" if self.damage_index >= 0 else "0.0"
        cargs = "".join(f", c{j}" for j in range(len(self.spec.criterion.parameters)))
        return f"v{i} = criterion(dn{i}, d1{i}, d2{i}, {tractions}, {damage}, {dissipated}{cargs})"

    def joint(self) -> str:
        """The bond's verdict from the three pairs': any of them, or all."""
        return (" or " if self.spec.fail_when_any else " and ").join(f"v{i}" for i in range(3))

    def check_lines(self, state_array: str):
        """The failure check of one bond (the lines of check_failure's body, per bond)."""
        inner = ["dis = 0.0", "rec = 0.0", "mdn = 0.0", "mds = 0.0"]
        for i in range(3):
            inner += self.opening(i)
            inner += self.evaluate(i, state_array, local_always=True)
            if self.law.energy is not None:
                inner.append(f"en{i} = law_energy({self.energy_args(i)})")
                inner.append(f"dis += en{i}[1]; rec += en{i}[0]")
                dissipated = f"en{i}[1]"
            else:
                inner.append(f"rec += 0.5 * (tx{i} * dx{i} + ty{i} * dy{i} + tz{i} * dz{i})")
                dissipated = "0.0"
            inner.append(f"mdn += dn{i} / 3.0; mds += (d1{i} * d1{i} + d2{i} * d2{i}) ** 0.5 / 3.0")
            inner.append(self.verdict(i, state_array, f"tn{i}, t1{i}, t2{i}", dissipated))
        return inner, self.joint()

    def cheap_check_lines(self, state_array: str):
        """Verdict of a criterion that reads only the opening and the damage: no law evaluation."""
        out = []
        for i in range(3):
            out += self.opening(i) + self.local_opening(i)
            out.append(self.verdict(i, state_array, "0.0, 0.0, 0.0", "0.0"))
        return out, self.joint()

    @staticmethod
    def fails():
        return ["failed[b] = 1", "n_failed += 1", INFO]

    def bond_forces_fused(self):
        """Each bond once (not once per side), then each tet gathers its faces in face order.

        Pass 1 (over bonds, owner view): frame, law, new state, global tractions tb (nb, 9),
        energies eb (nb, 2) when wanted, and -- with a criterion -- the failure check on the new
        state (failed[b], info[b] for failing bonds; returns how many fail). Pass 2 (over
        tets): f += the same products, in the same order, as the per-side kernel bond_forces
        (the other side's opening, frame and traction are bitwise the owner's, its weight the
        negative), then contacts. Results are bitwise those of bond_forces + check_failure."""
        spec = self.spec
        crit = spec.criterion
        L = ["@nb.njit(parallel=True, cache=True, error_model='numpy')",
             "def bond_forces_fused(X, u, f, coef, own, partner, bond, btet, bface, bnodes, active, contact,",
             "                      contact_k, params, pfield, state_old, state_new, tb, eb, energy,",
             "                      crit_params, failed, info):",
             '    """Bond forces (and contacts) into f, new law state, failure flags; returns the',
             '    number of bonds that fail now (0 without a criterion)."""']
        body = self.param_unpack_scalar()
        if crit is not None:
            body += self.criterion_unpack()
        body += ["T = coef.shape[1]", "NB = btet.shape[0]", "want_energy = energy.shape[1] == T",
                 "n_failed = 0", "for b in nb.prange(NB):", "    c = coef[bface[b], btet[b]]",
                 "    live = c != 0.0"]
        if crit is not None:
            body += ["    chk = active[b] != 0", "    if not (live or chk):", "        continue"]
        else:
            body += ["    if not live:", "        continue"]
        per = self.param_unpack_field() + self.bond_pairs()
        if (not self.law.frame_free) or crit is not None:
            per += self.frame(Q, P)
        law_part = []
        for i in range(3):
            law_part += self.opening(i)
            law_part += self.evaluate(i, "state_old")
            law_part += [f"state_new[{j}, {i}, b] = r{i}[{3 + j}]" for j in range(self.ns)]
            law_part.append(f"tb[b, {3 * i}] = tx{i}; tb[b, {3 * i + 1}] = ty{i}; tb[b, {3 * i + 2}] = tz{i}")
        if self.law.energy is not None:
            law_part += ["if want_energy:"] + _under(self.energy_lines())
            law_part.append("    eb[b, 0] = en0[0] + en1[0] + en2[0]")
            law_part.append("    eb[b, 1] = en0[1] + en1[1] + en2[1]")
        if crit is not None:
            per += ["if live:"] + _under(law_part) + ["if chk:"]
            full, joint = self.check_lines("state_new")
            if self.criterion_needs_law():
                per += _under(full + [f"if {joint}:"] + _under(self.fails()))
            else:
                cheap, cjoint = self.cheap_check_lines("state_new")
                per += _under(cheap + [f"if {cjoint}:"] + _under(full + self.fails()))
            per += ["    else:", "        failed[b] = 0"]
        else:
            per += law_part
        body += _under(per)

        # pass 2: per tet, faces in order
        face = ["b = bond[fa, t]", "owner = c > 0.0", "k = 3 * fa"] + [
            f"q{i} = own[{k}, t] * T + t" for i, k in enumerate(("k", "k + 1", "k + 2"))]
        face += [f"tx{i} = tb[b, {3 * i}]; ty{i} = tb[b, {3 * i + 1}]; tz{i} = tb[b, {3 * i + 2}]" for i in range(3)]
        face += self.face_forces()
        face.append("if want_energy:")
        if self.law.energy is None:
            energy = ["sgn = 1.0 if owner else -1.0"]
            for i in range(3):
                energy += [f"p{i} = partner[k + {i}, t]"] + self.opening(i, "sgn * ")
            face += _under(energy + [self.elastic_energy()])
        else:
            face += ["    if owner:", "        w3 = 4.0 * c", "        e_rec += w3 * eb[b, 0]",
                     "        e_dis += w3 * eb[b, 1]"]
        L.append(_indent(body + self.per_tet(face) + ["return n_failed"], 4))
        return "\n".join(L)

    def check_failure(self):
        L = ["@nb.njit(parallel=True, cache=True, error_model='numpy')",
             "def check_failure(X, u, bnodes, active, params, pfield, state, crit_params, failed, info):",
             '    """For every active bond: does the criterion hold (all three pairs, or any)?',
             "",
             "    Writes failed[b] (1 = fails now) and info[b] = (dissipated, recoverable) per unit",
             '    area summed over the pairs (J/m^2, x A/3 gives J), mean normal and shear opening."""']
        body = self.param_unpack_scalar() + self.criterion_unpack()
        body += ["for b in nb.prange(bnodes.shape[0]):",
                 "    failed[b] = 0",
                 "    if active[b] == 0:",
                 "        continue"]
        full, joint = self.check_lines("state")
        inner = self.param_unpack_field() + self.bond_pairs() + self.frame(Q, P) + full
        inner += [f"if {joint}:", "    failed[b] = 1", INFO]
        L.append(_indent(body + _under(inner), 4))
        return "\n".join(L)

    # ---------------------------------------------------------------- the per-tet loops
    @property
    def vectorisable(self) -> bool:
        """Each tet evaluates its own side of its bonds (``per_tet_obstacles``), no failure, no contact:
        the fast bond kernel, and the fused step's kernels (``slot_codegen``)."""
        return (not per_tet_obstacles(self.law, self.spec.field_parameters) and self.spec.criterion is None
                and not self.spec.contact)

    def bond_forces_vectorised(self):
        """Branch-free bond loop over blocks of tets (LLVM vectorises it; partners are gathered):
        ``slot_codegen.fast_bond_kernel``. Each face's own nodes are the tet's FACE_NODES[f] (fixed
        slots: contiguous loads and stores); the pairs are in the tet's own order, which is fine for
        a frame-free law (the consistent and lumped formulas are symmetric in the pairs, and
        t(-opening) = -t(opening)). Opening = partner - self on both sides, bitwise the negative of
        each other, so forces act and react exactly."""
        return slot_codegen.fast_bond_kernel(self)

    def kernels(self) -> str:
        """The bond kernels of the spec (without the header): ``bond_forces``, then ``bond_forces_fast``
        (a vectorisable spec) or ``bond_forces_fused``, and ``check_failure`` with a criterion."""
        parts = [self.bond_forces(), self.bond_forces_vectorised() if self.vectorisable else self.bond_forces_fused()]
        if self.spec.criterion is not None:
            parts.append(self.check_failure())
        return "\n\n\n".join(parts)

    def module(self):
        return self.header() + "\n\n\n" + self.kernels() + "\n"


def kernel_source(spec: KernelSpec) -> str:
    return _Gen(spec).module()


def cache_dir() -> Path:
    root = os.environ.get("GDEM_KERNEL_CACHE")
    path = Path(root) if root else Path.home() / ".cache" / "gdem_fracture" / "kernels"
    path.mkdir(parents=True, exist_ok=True)
    return path


_loaded: dict[str, object] = {}


def _source_of(fn) -> str:
    try:
        return inspect.getsource(fn)
    except (OSError, TypeError):
        return repr(fn)


def _module_source_of(fn) -> str:
    """The whole source of ``fn``'s module: numba freezes the module constants a law reads into the
    kernel, so an edited constant must give the kernel a new name too."""
    module = inspect.getmodule(fn)
    try:
        return inspect.getsource(module) if module is not None else ""
    except (OSError, TypeError):
        return ""


def _engine_sources() -> list[str]:
    """The engine modules whose compiled code a generated module inlines or calls (numba's cache
    does not notice when they change; the module's name does)."""
    from gdem_fracture.kernels import fused, tet_element, verlet

    return [inspect.getsource(m) for m in (tet_element, fused, verlet)]


def _as_spec(spec: KernelSpec | TractionSeparationLaw) -> KernelSpec:
    return KernelSpec(law=spec) if isinstance(spec, TractionSeparationLaw) else spec


def law_module(spec: KernelSpec | TractionSeparationLaw, body: str, kind: str, functions=()):
    """Generate and import a module of kernels for ``spec``'s law (a law alone: its plain spec).

    ``body``: Python source of numba functions that call the law's traction as ``law`` (its
    energy as ``law_energy``, the criterion as ``criterion``, and each (name, function) of
    ``functions`` by its name), e.g. lines built with ``_Gen(spec)``'s pieces; the module is
    ``_Gen(spec).header(functions)`` followed by ``body``, written to ``cache_dir()`` as
    ``{kind}_{law}[_{criterion}]_{hash}.py`` (the hash covers the source, the inlined functions
    and their modules' source, and the engine kernels, ``_engine_sources``) and imported once per process. A law
    that is not built in is compile-checked (``check_law_compiles``): an InputError naming it."""
    spec = _as_spec(spec)
    source = _Gen(spec).header(functions) + "\n\n\n" + body.rstrip("\n") + "\n"
    digest = hashlib.sha1()
    digest.update(source.encode())
    for text in _engine_sources():
        digest.update(text.encode())
    for _, fn in _Gen(spec).inlined(functions):
        digest.update(_source_of(fn).encode())
        digest.update(_module_source_of(fn).encode())
    tag = spec.law.name + (f"_{spec.criterion.name}" if spec.criterion else "")
    key = f"{kind}_{tag}_{digest.hexdigest()[:16]}"
    if key in _loaded:
        return _loaded[key]
    path = cache_dir() / f"{key}.py"
    if not path.exists() or path.read_text() != source:
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(source)
        os.replace(tmp, path)  # atomic: concurrent processes never see half a file
    module = import_module_from_file(path, f"gdem_fracture._generated.{key}")
    import constitutive

    if not constitutive.is_builtin(spec.law):  # the built-in laws are tested to compile
        check_law_compiles(module, spec.law)
    _loaded[key] = module
    return module


def bond_kernel_module(spec: KernelSpec | TractionSeparationLaw):
    """The imported generated module for ``spec`` (``bond_forces``, ``bond_forces_fast`` or
    ``bond_forces_fused``, and ``check_failure`` when a criterion is composed)."""
    spec = _as_spec(spec)
    return law_module(spec, _Gen(spec).kernels(), "bond_kernel")


def fused_kernel_module(law: TractionSeparationLaw):
    """The fused step's kernels for ``law`` (see ``kernels.fused``): the block loops
    ``slot_codegen.FusedGen`` generates with the law inlined, then the sweeps of ``fused_sweep.py``.
    Only for a law without ``per_tet_obstacles``."""
    spec = KernelSpec(law=law)
    why = per_tet_obstacles(law)
    if why:
        raise ValueError(f"law '{law.name}' cannot run in the fused step: {'; '.join(why)}")
    return law_module(spec, slot_codegen.FusedGen(_Gen(spec)).source(), "fused")


def _law_where(law) -> str:
    """' (file <path>)' for a law defined outside the laws package (a user's law file), else ''."""
    module, file, _ = _fn_ref(law.traction)
    return "" if module.startswith("constitutive.") or not file else f" (file {file})"


def numba_error_summary(exc: BaseException) -> str:
    """numba's (many-line) compile error in one short line: what failed, and where in the law."""
    import re

    lines = [ln.strip() for ln in str(exc).splitlines()]
    what = []
    for ln in lines:
        if not ln or ln.startswith(("Failed in ", "During:", "File ", "^", "<source elided>", ">>>")):
            if what and not ln:
                break
            continue
        what.append(ln)
        if len(what) == 2:
            break
    sig = next((ln[3:].strip() for ln in lines if ln.startswith(">>>")), "")
    text = " ".join(what) + (f" {sig}" if sig and sig not in " ".join(what) else "")
    where = re.findall(r'File "([^"]+)", line (\d+)', str(exc))
    code = ""
    for i, ln in enumerate(lines):
        if ln == "^" and i > 0:
            code = lines[i - 1]
    if where:
        text += f" (at {Path(where[-1][0]).name} line {where[-1][1]}" + (f": {code}" if code else "") + ")"
    return text[:400]


#: what a law must keep to (docs/howto-user-law.md), for the fix of a law numba cannot compile
LAW_RULES = ("keep traction() (and energy()) to plain float arithmetic, if/else, loops, math functions and module "
             "constants, returning the same number of floats on every path (see docs/howto-user-law.md)")


def check_law_compiles(module, law: TractionSeparationLaw) -> None:
    """Compile the law's traction (and energy) alone for float64 arguments, as the generated
    kernels call them: a law numba cannot compile, or one that returns the wrong number of
    values, is an InputError naming the law -- when the system is built (``gdem check``), not in
    the middle of the first step's kernel compilation. Cached by numba like the kernels."""
    import numba as nb
    from numba.core import errors, types

    from gdem_fracture.errors import InputError

    if any(ins.opname == "RAISE_VARARGS" for fn in (law.traction, law.energy) if fn is not None
           for ins in dis.get_instructions(fn)):
        # a law that raises keeps numba from running the kernel's bond loop in parallel, and numba says so
        # in a many-line warning at each compilation; the engine reports the law's exception itself
        # (law_faults.law_fault_from_exception), so that warning is not shown
        import warnings

        warnings.filterwarnings("ignore", message=r"(?s).*prange or pndindex loop will not be executed in parallel",
                                category=errors.NumbaPerformanceWarning)
    sig = (nb.float64,) * (3 + len(law.parameters) + len(law.state))
    wanted = [("law", "traction", 3 + len(law.state), "tn, ts1, ts2" + "".join(f", {s.name}" for s in law.state))]
    if law.energy is not None:
        wanted.append(("law_energy", "energy", 2, "recoverable, dissipated"))
    for attr, what, n_out, names in wanted:
        dispatcher = getattr(module, attr, None)
        if dispatcher is None:
            continue
        try:
            dispatcher.compile(sig)
        except errors.NumbaError as exc:
            raise InputError(f"bond law '{law.name}'{_law_where(law)}: numba cannot compile its {what}(): "
                             f"{numba_error_summary(exc)}", LAW_RULES) from None
        cres = dispatcher.overloads.get(sig)
        ret = cres.signature.return_type if cres is not None else None
        if ret is not None and not (isinstance(ret, types.BaseTuple) and len(ret) == n_out and all(
                isinstance(x, (types.Float, types.Integer, types.Boolean)) for x in ret)):
            raise InputError(f"bond law '{law.name}'{_law_where(law)}: its {what}() returns {ret}, not {n_out} "
                             f"numbers ({names})", f"return exactly {n_out} floats on every path; " + LAW_RULES)
