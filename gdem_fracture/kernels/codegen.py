"""Generate the bond kernels of a traction-separation law, at compiled speed.

A law is a pure scalar function (see ``constitutive.law``). The kernels that loop over
tets and their bonds are generated as Python source for that law (and for the failure
criterion composed with it, if any), written as a module to a cache folder and
imported: numba inlines the law into the loop, and its on-disk cache is hit by the
next process (a kernel built by a closure would recompile in every process). The file
name carries a hash of the source, of the engine's element kernel and of the law's
and criterion's code, so any change produces a fresh kernel.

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
from gdem_fracture.kernels import tet_element
from gdem_fracture.kernels.law_import import import_module_from_file

GENERATOR_VERSION = "5"


@dataclass(frozen=True)
class KernelSpec:
    """What the generated kernels are specialised for."""

    law: TractionSeparationLaw
    field_parameters: tuple[str, ...] = ()  # law parameters given per bond (arrays)
    criterion: object | None = None  # constitutive.failure.FailureCriterion
    fail_when_any: bool = False  # bond fails when one integration point fails (else all three)
    contact: bool = False  # compression-only contact on the faces of deleted bonds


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
    def param_unpack_scalar(self):
        out = []
        for j, p in enumerate(self.law.parameters):
            if p.name not in self.field_index:
                out.append(f"lp{j} = params[{j}]")
        return out or ["pass"]

    def param_unpack_field(self):
        return [f"lp{j} = pfield[{self.field_index[p.name]}, b]"
                for j, p in enumerate(self.law.parameters) if p.name in self.field_index]

    def law_args(self, opening: str, i: int, state_array: str):
        args = [opening] + [f"lp{j}" for j in range(self.np)] + [f"{state_array}[{j}, {i}, b]" for j in range(self.ns)]
        return ", ".join(args)

    @staticmethod
    def frame(q, p):
        """Bond frame from the mid-surface of the two faces: pairs (q[i], p[i]) in owner order."""
        return [
            f"mx0 = X[0, {q[0]}] + 0.5 * (u[0, {q[0]}] + u[0, {p[0]}])",
            f"my0 = X[1, {q[0]}] + 0.5 * (u[1, {q[0]}] + u[1, {p[0]}])",
            f"mz0 = X[2, {q[0]}] + 0.5 * (u[2, {q[0]}] + u[2, {p[0]}])",
            f"ex1 = X[0, {q[1]}] + 0.5 * (u[0, {q[1]}] + u[0, {p[1]}]) - mx0",
            f"ey1 = X[1, {q[1]}] + 0.5 * (u[1, {q[1]}] + u[1, {p[1]}]) - my0",
            f"ez1 = X[2, {q[1]}] + 0.5 * (u[2, {q[1]}] + u[2, {p[1]}]) - mz0",
            f"ex2 = X[0, {q[2]}] + 0.5 * (u[0, {q[2]}] + u[0, {p[2]}]) - mx0",
            f"ey2 = X[1, {q[2]}] + 0.5 * (u[1, {q[2]}] + u[1, {p[2]}]) - my0",
            f"ez2 = X[2, {q[2]}] + 0.5 * (u[2, {q[2]}] + u[2, {p[2]}]) - mz0",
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

    def evaluate(self, i: int, state_array: str, local_always: bool = False):
        """Law at pair i: openings dx{i}.. (owner convention) -> global tractions tx{i}.. and r{i}."""
        law = self.law
        out = []
        if law.frame_free and not local_always:
            out.append(f"r{i} = law({self.law_args(f'dx{i}, dy{i}, dz{i}', i, state_array)})")
            out.append(f"tx{i} = r{i}[0]; ty{i} = r{i}[1]; tz{i} = r{i}[2]")
            return out
        out += [
            f"dn{i} = dx{i} * nx + dy{i} * ny + dz{i} * nz",
            f"d1{i} = dx{i} * ax + dy{i} * ay + dz{i} * az",
            f"d2{i} = dx{i} * bx + dy{i} * by + dz{i} * bz",
        ]
        if law.frame_free:  # evaluated in global axes, traction projected on the frame afterwards
            out.append(f"r{i} = law({self.law_args(f'dx{i}, dy{i}, dz{i}', i, state_array)})")
            out.append(f"tx{i} = r{i}[0]; ty{i} = r{i}[1]; tz{i} = r{i}[2]")
            out.append(f"tn{i} = tx{i} * nx + ty{i} * ny + tz{i} * nz")
            out.append(f"t1{i} = tx{i} * ax + ty{i} * ay + tz{i} * az")
            out.append(f"t2{i} = tx{i} * bx + ty{i} * by + tz{i} * bz")
        else:
            out.append(f"r{i} = law({self.law_args(f'dn{i}, d1{i}, d2{i}', i, state_array)})")
            out.append(f"tn{i} = r{i}[0]; t1{i} = r{i}[1]; t2{i} = r{i}[2]")
            out.append(f"tx{i} = tn{i} * nx + t1{i} * ax + t2{i} * bx")
            out.append(f"ty{i} = tn{i} * ny + t1{i} * ay + t2{i} * by")
            out.append(f"tz{i} = tn{i} * nz + t1{i} * az + t2{i} * bz")
        return out

    def energy_args(self, i: int):
        """Arguments of energy() at pair i: opening as the law saw it, and the new state."""
        opening = f"dx{i}, dy{i}, dz{i}" if self.law.frame_free else f"dn{i}, d1{i}, d2{i}"
        args = [opening] + [f"lp{j}" for j in range(self.np)] + [f"r{i}[{3 + j}]" for j in range(self.ns)]
        return ", ".join(args)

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
        body = self.param_unpack_scalar()
        body += [
            "T = coef.shape[1]",
            "want_energy = energy.shape[1] == T",
            "for t in nb.prange(T):",
            "    e_rec = 0.0",
            "    e_dis = 0.0",
            "    e_con = 0.0",
            "    for fa in range(4):",
            "        c = coef[fa, t]",
            "        if c != 0.0:",
        ]
        face = [
            "b = bond[fa, t]",
            "owner = c > 0.0",
            "sgn = 1.0 if owner else -1.0",
            "k = 3 * fa",
            "q0 = own[k, t] * T + t; p0 = partner[k, t]",
            "q1 = own[k + 1, t] * T + t; p1 = partner[k + 1, t]",
            "q2 = own[k + 2, t] * T + t; p2 = partner[k + 2, t]",
        ]
        face += self.param_unpack_field()
        if not self.law.frame_free:
            face += self.frame(("q0", "q1", "q2"), ("p0", "p1", "p2"))
        for i in range(3):
            face += [
                f"dx{i} = sgn * (u[0, p{i}] - u[0, q{i}])",
                f"dy{i} = sgn * (u[1, p{i}] - u[1, q{i}])",
                f"dz{i} = sgn * (u[2, p{i}] - u[2, q{i}])",
            ]
            face += self.evaluate(i, "state_old")
            if self.ns:
                face.append("if owner:")
                face += [f"    state_new[{j}, {i}, b] = r{i}[{3 + j}]" for j in range(self.ns)]
        if self.lumped:
            face.append("w = 4.0 * c")
            for i in range(3):
                face.append(f"gx{i} = w * tx{i}; gy{i} = w * ty{i}; gz{i} = w * tz{i}")
        else:
            face.append("sx = tx0 + tx1 + tx2; sy = ty0 + ty1 + ty2; sz = tz0 + tz1 + tz2")
            for i in range(3):
                face.append(f"gx{i} = c * (sx + tx{i}); gy{i} = c * (sy + ty{i}); gz{i} = c * (sz + tz{i})")
        for i in range(3):
            face.append(f"f[0, q{i}] += gx{i}; f[1, q{i}] += gy{i}; f[2, q{i}] += gz{i}")
        face.append("if want_energy:")
        if self.law.energy is None:
            # elastic law: 1/2 F . opening, half counted by each side
            face.append("    e_rec += 0.25 * sgn * (" + " + ".join(
                f"gx{i} * dx{i} + gy{i} * dy{i} + gz{i} * dz{i}" for i in range(3)) + ")")
        else:
            face.append("    if owner:")
            face.append("        w3 = 4.0 * c")
            for i in range(3):
                face.append(f"        en{i} = law_energy({self.energy_args(i)})")
            face.append("        e_rec += w3 * (en0[0] + en1[0] + en2[0])")
            face.append("        e_dis += w3 * (en0[1] + en1[1] + en2[1])")
        body += [" " * 12 + line if line else "" for line in face]
        if self.spec.contact:
            body += self.contact_lines()
        body += [
            "    if want_energy:",
            "        energy[1, t] = e_rec",
            "        energy[2, t] = e_dis",
            "        energy[3, t] = e_con",
        ]
        L.append(_indent(body, 4))
        return "\n".join(L)

    def contact_lines(self) -> list[str]:
        """Compression-only contact on the faces of deleted (or unbonded) bonds, per tet (both kernels)."""
        body = [
            "    for fa in range(4):",
            "        cc = contact[fa, t]",
            "        if cc != 0.0:",
        ]
        con = [
            "sgn = 1.0 if cc > 0.0 else -1.0",
            "k = 3 * fa",
            "q0 = own[k, t] * T + t; p0 = partner[k, t]",
            "q1 = own[k + 1, t] * T + t; p1 = partner[k + 1, t]",
            "q2 = own[k + 2, t] * T + t; p2 = partner[k + 2, t]",
        ]
        con += self.frame(("q0", "q1", "q2"), ("p0", "p1", "p2"))
        con.append("w = 4.0 * cc")
        for i in range(3):
            con += [
                f"dn{i} = sgn * ((u[0, p{i}] - u[0, q{i}]) * nx + (u[1, p{i}] - u[1, q{i}]) * ny"
                f" + (u[2, p{i}] - u[2, q{i}]) * nz)",
                f"if dn{i} < 0.0:",
                f"    tn = contact_k * dn{i}",
                "    f[0, q%d] += w * tn * nx; f[1, q%d] += w * tn * ny; f[2, q%d] += w * tn * nz" % (i, i, i),
                "    if want_energy and cc > 0.0:",
                f"        e_con += 4.0 * cc * 0.5 * contact_k * dn{i} * dn{i}",
            ]
        body += [" " * 12 + line for line in con]
        return body

    # ---------------------------------------------------------------- fused kernel
    def criterion_needs_law(self) -> bool:
        """Does the criterion read the tractions or the dissipated energy (else only opening and damage)?"""
        fn = self.spec.criterion.failed
        args = list(inspect.signature(fn).parameters)
        read = _arguments_read(fn)
        return any(a in read for a in args[3:6] + args[7:8])

    def check_lines(self, state_array: str):
        """The failure check of one bond (the lines of check_failure's body, per bond)."""
        spec = self.spec
        n_crit = len(spec.criterion.parameters)
        cargs = ", ".join(f"c{j}" for j in range(n_crit))
        extra = (", " + cargs) if cargs else ""
        inner = ["dis = 0.0", "rec = 0.0", "mdn = 0.0", "mds = 0.0"]
        verdicts = []
        for i in range(3):
            inner += [
                f"dx{i} = u[0, p{i}] - u[0, q{i}]",
                f"dy{i} = u[1, p{i}] - u[1, q{i}]",
                f"dz{i} = u[2, p{i}] - u[2, q{i}]",
            ]
            inner += self.evaluate(i, state_array, local_always=True)
            damage = f"{state_array}[{self.damage_index}, {i}, b]" if self.damage_index >= 0 else "0.0"
            if self.law.energy is not None:
                inner.append(f"en{i} = law_energy({self.energy_args(i)})")
                inner.append(f"dis += en{i}[1]; rec += en{i}[0]")
                dissipated = f"en{i}[1]"
            else:
                inner.append(f"rec += 0.5 * (tx{i} * dx{i} + ty{i} * dy{i} + tz{i} * dz{i})")
                dissipated = "0.0"
            inner.append(f"mdn += dn{i} / 3.0; mds += (d1{i} * d1{i} + d2{i} * d2{i}) ** 0.5 / 3.0")
            inner.append(f"v{i} = criterion(dn{i}, d1{i}, d2{i}, tn{i}, t1{i}, t2{i}, {damage}, {dissipated}{extra})")
            verdicts.append(f"v{i}")
        joint = " or ".join(verdicts) if spec.fail_when_any else " and ".join(verdicts)
        return inner, joint

    def cheap_check_lines(self, state_array: str):
        """Verdict of a criterion that reads only the opening and the damage: no law evaluation."""
        spec = self.spec
        n_crit = len(spec.criterion.parameters)
        cargs = ", ".join(f"c{j}" for j in range(n_crit))
        extra = (", " + cargs) if cargs else ""
        out = []
        verdicts = []
        for i in range(3):
            out += [
                f"dx{i} = u[0, p{i}] - u[0, q{i}]",
                f"dy{i} = u[1, p{i}] - u[1, q{i}]",
                f"dz{i} = u[2, p{i}] - u[2, q{i}]",
                f"dn{i} = dx{i} * nx + dy{i} * ny + dz{i} * nz",
                f"d1{i} = dx{i} * ax + dy{i} * ay + dz{i} * az",
                f"d2{i} = dx{i} * bx + dy{i} * by + dz{i} * bz",
            ]
            damage = f"{state_array}[{self.damage_index}, {i}, b]" if self.damage_index >= 0 else "0.0"
            out.append(f"v{i} = criterion(dn{i}, d1{i}, d2{i}, 0.0, 0.0, 0.0, {damage}, 0.0{extra})")
            verdicts.append(f"v{i}")
        joint = " or ".join(verdicts) if spec.fail_when_any else " and ".join(verdicts)
        return out, joint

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
            body += [f"c{j} = crit_params[{j}]" for j in range(len(crit.parameters))]
        body += ["T = coef.shape[1]", "NB = btet.shape[0]", "want_energy = energy.shape[1] == T",
                 "n_failed = 0", "for b in nb.prange(NB):", "    c = coef[bface[b], btet[b]]",
                 "    live = c != 0.0"]
        if crit is not None:
            body += ["    chk = active[b] != 0", "    if not (live or chk):", "        continue"]
        else:
            body += ["    if not live:", "        continue"]
        per = []
        per += self.param_unpack_field()
        for i in range(3):
            per.append(f"q{i} = bnodes[b, 0, {i}]; p{i} = bnodes[b, 1, {i}]")
        if (not self.law.frame_free) or crit is not None:
            per += self.frame(("q0", "q1", "q2"), ("p0", "p1", "p2"))
        law_part = []
        for i in range(3):
            law_part += [
                f"dx{i} = u[0, p{i}] - u[0, q{i}]",
                f"dy{i} = u[1, p{i}] - u[1, q{i}]",
                f"dz{i} = u[2, p{i}] - u[2, q{i}]",
            ]
            law_part += self.evaluate(i, "state_old")
            law_part += [f"state_new[{j}, {i}, b] = r{i}[{3 + j}]" for j in range(self.ns)]
            law_part.append(f"tb[b, {3 * i}] = tx{i}; tb[b, {3 * i + 1}] = ty{i}; tb[b, {3 * i + 2}] = tz{i}")
        if self.law.energy is not None:
            law_part.append("if want_energy:")
            for i in range(3):
                law_part.append(f"    en{i} = law_energy({self.energy_args(i)})")
            law_part.append("    eb[b, 0] = en0[0] + en1[0] + en2[0]")
            law_part.append("    eb[b, 1] = en0[1] + en1[1] + en2[1]")
        if crit is not None:
            per.append("if live:")
            per += ["    " + x for x in law_part]
            per.append("if chk:")
            full, joint = self.check_lines("state_new")
            if self.criterion_needs_law():
                per += ["    " + x for x in full]
                per += [f"    if {joint}:", "        failed[b] = 1", "        n_failed += 1",
                        "        info[b, 0] = dis; info[b, 1] = rec; info[b, 2] = mdn; info[b, 3] = mds",
                        "    else:", "        failed[b] = 0"]
            else:
                cheap, cjoint = self.cheap_check_lines("state_new")
                per += ["    " + x for x in cheap]
                per += [f"    if {cjoint}:"]
                per += ["        " + x for x in full]
                per += ["        failed[b] = 1", "        n_failed += 1",
                        "        info[b, 0] = dis; info[b, 1] = rec; info[b, 2] = mdn; info[b, 3] = mds",
                        "    else:", "        failed[b] = 0"]
        else:
            per += law_part
        body += ["    " + x for x in per]

        # pass 2: per tet, faces in order
        body += [
            "for t in nb.prange(T):",
            "    e_rec = 0.0",
            "    e_dis = 0.0",
            "    e_con = 0.0",
            "    for fa in range(4):",
            "        c = coef[fa, t]",
            "        if c != 0.0:",
        ]
        face = [
            "b = bond[fa, t]",
            "owner = c > 0.0",
            "k = 3 * fa",
            "q0 = own[k, t] * T + t",
            "q1 = own[k + 1, t] * T + t",
            "q2 = own[k + 2, t] * T + t",
        ]
        for i in range(3):
            face.append(f"tx{i} = tb[b, {3 * i}]; ty{i} = tb[b, {3 * i + 1}]; tz{i} = tb[b, {3 * i + 2}]")
        if self.lumped:
            face.append("w = 4.0 * c")
            for i in range(3):
                face.append(f"gx{i} = w * tx{i}; gy{i} = w * ty{i}; gz{i} = w * tz{i}")
        else:
            face.append("sx = tx0 + tx1 + tx2; sy = ty0 + ty1 + ty2; sz = tz0 + tz1 + tz2")
            for i in range(3):
                face.append(f"gx{i} = c * (sx + tx{i}); gy{i} = c * (sy + ty{i}); gz{i} = c * (sz + tz{i})")
        for i in range(3):
            face.append(f"f[0, q{i}] += gx{i}; f[1, q{i}] += gy{i}; f[2, q{i}] += gz{i}")
        face.append("if want_energy:")
        if self.law.energy is None:
            face.append("    sgn = 1.0 if owner else -1.0")
            for i in range(3):
                face += [
                    f"    p{i} = partner[k + {i}, t]",
                    f"    dx{i} = sgn * (u[0, p{i}] - u[0, q{i}])",
                    f"    dy{i} = sgn * (u[1, p{i}] - u[1, q{i}])",
                    f"    dz{i} = sgn * (u[2, p{i}] - u[2, q{i}])",
                ]
            face.append("    e_rec += 0.25 * sgn * (" + " + ".join(
                f"gx{i} * dx{i} + gy{i} * dy{i} + gz{i} * dz{i}" for i in range(3)) + ")")
        else:
            face.append("    if owner:")
            face.append("        w3 = 4.0 * c")
            face.append("        e_rec += w3 * eb[b, 0]")
            face.append("        e_dis += w3 * eb[b, 1]")
        body += [" " * 12 + line if line else "" for line in face]
        if spec.contact:
            body += self.contact_lines()
        body += [
            "    if want_energy:",
            "        energy[1, t] = e_rec",
            "        energy[2, t] = e_dis",
            "        energy[3, t] = e_con",
            "return n_failed",
        ]
        L.append(_indent(body, 4))
        return "\n".join(L)

    @property
    def vectorisable(self) -> bool:
        """A frame-free law without history, no failure, no per-bond fields: the fast path."""
        return (self.law.frame_free and not self.ns and self.spec.criterion is None and not self.spec.contact
                and not self.field_index)

    def bond_forces_vectorised(self):
        """Branch-free bond loop over blocks of tets (LLVM vectorises it; partners are gathered).

        Each face's own nodes are the tet's FACE_NODES[f] (fixed slots: contiguous loads and
        stores); the pairs are in the tet's own order, which is fine for a frame-free law
        (the consistent and lumped formulas are symmetric in the pairs, and
        t(-opening) = -t(opening)). Opening = partner - self on both sides, bitwise the
        negative of each other, so forces act and react exactly. A face without a bond has
        coefficient 0 and partners pointing at its own nodes."""
        face_nodes = ((1, 2, 3), (0, 3, 2), (0, 1, 3), (0, 2, 1))
        own = [f"{c}{a}" for a in range(4) for c in ("ux", "uy", "uz")]
        out = [f"{c}{a}" for a in range(4) for c in ("fx", "fy", "fz")]
        part = [f"pi{fa}{i}" for fa in range(4) for i in range(3)]
        coefs = [f"cf{fa}" for fa in range(4)]
        args = ", ".join(["ux", "uy", "uz"] + own + out + part + coefs
                         + [f"lp{j}" for j in range(self.np)] + ["energy", "want_energy"])
        L = ["@nb.njit(cache=True, error_model='numpy', boundscheck=False, _noalias=True)", f"def bond_block({args}):",
             "    for t in range(cf0.shape[0]):"]
        body = []
        for a in range(4):
            body.append(f"gx{a} = 0.0; gy{a} = 0.0; gz{a} = 0.0")
        body.append("eb = 0.0")
        for fa, nodes in enumerate(face_nodes):
            body.append(f"c = cf{fa}[t]")
            for i, a in enumerate(nodes):
                body += [
                    f"q = pi{fa}{i}[t]",
                    f"dx{i} = ux[q] - ux{a}[t]; dy{i} = uy[q] - uy{a}[t]; dz{i} = uz[q] - uz{a}[t]",
                    f"r{i} = law(dx{i}, dy{i}, dz{i}{''.join(f', lp{j}' for j in range(self.np))})",
                ]
            if self.lumped:
                for i, a in enumerate(nodes):
                    body.append(f"hx = 4.0 * c * r{i}[0]; hy = 4.0 * c * r{i}[1]; hz = 4.0 * c * r{i}[2]")
                    body.append(f"gx{a} += hx; gy{a} += hy; gz{a} += hz")
                    body.append(f"eb += hx * dx{i} + hy * dy{i} + hz * dz{i}")
            else:
                body.append("sx = r0[0] + r1[0] + r2[0]; sy = r0[1] + r1[1] + r2[1]; sz = r0[2] + r1[2] + r2[2]")
                for i, a in enumerate(nodes):
                    body.append(f"hx = c * (sx + r{i}[0]); hy = c * (sy + r{i}[1]); hz = c * (sz + r{i}[2])")
                    body.append(f"gx{a} += hx; gy{a} += hy; gz{a} += hz")
                    body.append(f"eb += hx * dx{i} + hy * dy{i} + hz * dz{i}")
        for a in range(4):
            body.append(f"fx{a}[t] += gx{a}; fy{a}[t] += gy{a}; fz{a}[t] += gz{a}")
        body += ["if want_energy:", "    energy[t] = 0.25 * eb"]
        L.append(_indent(body, 8))
        block = "\n".join(L)

        sl = "[lo:hi]"
        call_own = ", ".join(f"U[{c}, {a}, lo:hi]" for a in range(4) for c in range(3))
        call_out = ", ".join(f"F[{c}, {a}, lo:hi]" for a in range(4) for c in range(3))
        call_part = ", ".join(f"pfix[{k}, lo:hi]" for k in range(12))
        call_coef = ", ".join(f"cabs[{fa}, lo:hi]" for fa in range(4))
        call_params = "".join(f", lp{j}" for j in range(self.np))
        D = ["@nb.njit(parallel=True, cache=True, error_model='numpy')",
             "def bond_forces_fast(u, f, pfix, cabs, params, energy):",
             '    """Adds the bond forces to f (3, 4T); energy (4, T) or (4, 0): row 1 gets bond energy."""',
             "    T = cabs.shape[1]",
             "    U = u.reshape((3, 4, T))",
             "    F = f.reshape((3, 4, T))",
             "    want = energy.shape[1] == T",
             "    e1 = energy[1]",
             ] + [f"    lp{j} = params[{j}]" for j in range(self.np)] + [
             "    n_blocks = (T + 2047) // 2048",
             "    for blk in nb.prange(n_blocks):",
             "        lo = blk * 2048",
             "        hi = min(T, lo + 2048)",
             "        e = e1[lo:hi] if want else e1",
             f"        bond_block(u[0], u[1], u[2], {call_own}, {call_out}, {call_part}, {call_coef}{call_params}, e, want)",
             ]
        del sl
        return block + "\n\n\n" + "\n".join(D)

    def check_failure(self):
        spec = self.spec
        crit = spec.criterion
        n_crit = len(crit.parameters)
        L = ["@nb.njit(parallel=True, cache=True, error_model='numpy')",
             "def check_failure(X, u, nodes, active, params, pfield, state, crit_params, failed, info):",
             '    """For every active bond: does the criterion hold (all three pairs, or any)?',
             "",
             "    Writes failed[b] (1 = fails now) and info[b] = (dissipated, recoverable) per unit",
             '    area summed over the pairs (J/m^2, x A/3 gives J), mean normal and shear opening."""']
        body = self.param_unpack_scalar()
        body += [f"c{j} = crit_params[{j}]" for j in range(n_crit)]
        body += ["for b in nb.prange(nodes.shape[0]):",
                 "    failed[b] = 0",
                 "    if active[b] == 0:",
                 "        continue"]
        inner = []
        inner += self.param_unpack_field()
        for i in range(3):
            inner.append(f"q{i} = nodes[b, 0, {i}]; p{i} = nodes[b, 1, {i}]")
        inner += self.frame(("q0", "q1", "q2"), ("p0", "p1", "p2"))
        cargs = ", ".join(f"c{j}" for j in range(n_crit))
        verdicts = []
        inner += ["dis = 0.0", "rec = 0.0", "mdn = 0.0", "mds = 0.0"]
        for i in range(3):
            inner += [
                f"dx{i} = u[0, p{i}] - u[0, q{i}]",
                f"dy{i} = u[1, p{i}] - u[1, q{i}]",
                f"dz{i} = u[2, p{i}] - u[2, q{i}]",
            ]
            inner += self.evaluate(i, "state", local_always=True)
            damage = f"state[{self.damage_index}, {i}, b]" if self.damage_index >= 0 else "0.0"
            if self.law.energy is not None:
                inner.append(f"en{i} = law_energy({self.energy_args(i)})")
                inner.append(f"dis += en{i}[1]; rec += en{i}[0]")
                dissipated = f"en{i}[1]"
            else:
                inner.append(f"rec += 0.5 * (tx{i} * dx{i} + ty{i} * dy{i} + tz{i} * dz{i})")
                dissipated = "0.0"
            inner.append(f"mdn += dn{i} / 3.0; mds += (d1{i} * d1{i} + d2{i} * d2{i}) ** 0.5 / 3.0")
            extra = (", " + cargs) if cargs else ""
            inner.append(f"v{i} = criterion(dn{i}, d1{i}, d2{i}, tn{i}, t1{i}, t2{i}, {damage}, {dissipated}{extra})")
            verdicts.append(f"v{i}")
        joint = " or ".join(verdicts) if spec.fail_when_any else " and ".join(verdicts)
        inner += [f"if {joint}:", "    failed[b] = 1",
                  "info[b, 0] = dis", "info[b, 1] = rec", "info[b, 2] = mdn", "info[b, 3] = mds"]
        body += ["    " + line for line in inner]
        L.append(_indent(body, 4))
        return "\n".join(L)

    def module(self):
        law = self.law
        lm, lf, lq = _fn_ref(law.traction)
        head = [
            f"# Generated by gdem_fracture.kernels.codegen (v{GENERATOR_VERSION}) for bond law '{law.name}'"
            + (f" with failure criterion '{self.spec.criterion.name}'" if self.spec.criterion else "") + ".",
            "# Do not edit: rewritten whenever the law or the engine kernels change (the name carries a hash).",
            "import numba as nb",
            "",
            "from gdem_fracture.kernels.law_import import import_law_function",
            "",
            f"law = nb.njit(inline='always', cache=True)(import_law_function({lm!r}, {lf!r}, {lq!r}))",
        ]
        if law.energy is not None:
            em, ef, eq = _fn_ref(law.energy)
            head.append(f"law_energy = nb.njit(inline='always', cache=True)(import_law_function({em!r}, {ef!r}, {eq!r}))")
        if self.spec.criterion is not None:
            cm, cf, cq = _fn_ref(self.spec.criterion.failed)
            head.append(f"criterion = nb.njit(inline='always', cache=True)(import_law_function({cm!r}, {cf!r}, {cq!r}))")
        parts = ["\n".join(head), self.bond_forces()]
        if self.vectorisable:
            parts.append(self.bond_forces_vectorised())
        else:
            parts.append(self.bond_forces_fused())
        if self.spec.criterion is not None:
            parts.append(self.check_failure())
        return "\n\n\n".join(parts) + "\n"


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


def bond_kernel_module(spec: KernelSpec | TractionSeparationLaw):
    """The imported generated module for ``spec`` (``bond_forces``, and ``check_failure``
    when a criterion is composed)."""
    if isinstance(spec, TractionSeparationLaw):
        spec = KernelSpec(law=spec)
    source = kernel_source(spec)
    digest = hashlib.sha1()
    digest.update(source.encode())
    digest.update(inspect.getsource(tet_element).encode())
    for fn in (spec.law.traction, spec.law.energy, spec.criterion.failed if spec.criterion else None):
        if fn is not None:
            digest.update(_source_of(fn).encode())
    tag = spec.law.name + (f"_{spec.criterion.name}" if spec.criterion else "")
    key = f"bond_kernel_{tag}_{digest.hexdigest()[:16]}"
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
