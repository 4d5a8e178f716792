"""Kernels of the adaptive mode: the insertion check of candidate faces and the forces of
inserted (cohesive) faces, both generated from the law's declaration (the tets' stresses come
from the element kernel, ``tet_element.element_forces``, or in small strain from
``tet_element.subset_stresses`` for the tets next to candidate faces alone). The check visits the
faces listed in ``ids`` (those that may ever be inserted), not every interior face.

A candidate face is an interior face of the shared-node mesh. Its traction is taken from the
mean of the two adjacent tets' stresses (constant-strain tets: one stress each), in the tets'
material frame (the co-rotated stretch U - I, so a rigid rotation gives no traction), on the
face's reference normal N (out of the owner tet) and the reference frame (N, A, B), A along the
owner's first face edge, B = N x A -- the frame the bond kernels build from the face's
mid-surface, so the insertion traction (tn, ts1, ts2) is the one the cohesive law then starts
from. ``law.effective_traction(tn, ts1, ts2, <parameters>)`` is compared with the strength
parameter the law names (``law.strength``), per face when it is a random field.

An inserted face holds three node pairs (owner corner, partner corner at the same vertex); the
nodes are read through ``node_of`` (corner -> node), so a vertex split later moves the pair
apart without touching the face. Per face the law runs at the three pairs exactly as in a
particle bond (``codegen._Gen``: frame, opening, law, lumped or consistent weights); the forces
are written per face in parallel and scattered serially (the inserted faces are few).
"""
from __future__ import annotations

import numba as nb

from gdem_fracture.kernels.codegen import KernelSpec, _Gen, law_module


@nb.njit(cache=True)
def scatter_face_forces(node_of, corners, ids, fq, f):
    """f += the inserted faces' forces: +fq on the owner's three nodes, -fq on the partner's
    (serial, in face order: deterministic and race-free)."""
    for k in range(ids.shape[0]):
        b = ids[k]
        for i in range(3):
            q = node_of[corners[b, 0, i]]
            p = node_of[corners[b, 1, i]]
            for c in range(3):
                g = fq[k, 3 * i + c]
                f[c, q] += g
                f[c, p] -= g


class _FaceGen(_Gen):
    """The two law-dependent kernels of the adaptive mode (see the module docstring)."""

    def check_faces(self):
        law = self.law
        eff_args = ", ".join(["tn", "t1", "t2"] + [f"lp{j}" for j in range(self.np)])
        strength = [p.name for p in law.parameters].index(law.strength)
        L = ["@nb.njit(parallel=True, cache=True, error_model='numpy')",
             "def check_faces(sig, pairs, normal, axis, candidate, ids, params, pfield, margin, tloc, front, tvert, von):",
             '    """margin[b] = effective traction - strength of each candidate face b among ``ids`` (else',
             '    -1; the faces not in ``ids`` are left alone), tloc[b]',
             '    its local traction (tn, ts1, ts2): of the mean stress of its tets, or, on a front face',
             '    (front[b]), of the largest of its vertex tractions tvert[b, i] where von[b, i]',
             '    (adaptive.front); returns how many faces are at or past their strength."""']
        body = self.param_unpack_scalar()
        body += ["n_over = 0", "for k in nb.prange(ids.shape[0]):", "    b = ids[k]", "    if candidate[b] == 0:",
                 "        margin[b] = -1.0", "        continue"]
        per = self.param_unpack_field()
        per += [
            "ta = pairs[b, 0]; tb = pairs[b, 1]",
            "sxx = 0.5 * (sig[0, ta] + sig[0, tb]); syy = 0.5 * (sig[1, ta] + sig[1, tb])",
            "szz = 0.5 * (sig[2, ta] + sig[2, tb]); syz = 0.5 * (sig[3, ta] + sig[3, tb])",
            "sxz = 0.5 * (sig[4, ta] + sig[4, tb]); sxy = 0.5 * (sig[5, ta] + sig[5, tb])",
            "nx = normal[b, 0]; ny = normal[b, 1]; nz = normal[b, 2]",
            "ax = axis[b, 0]; ay = axis[b, 1]; az = axis[b, 2]",
            "bx = ny * az - nz * ay; by = nz * ax - nx * az; bz = nx * ay - ny * ax",
            "tx = sxx * nx + sxy * ny + sxz * nz",
            "ty = sxy * nx + syy * ny + syz * nz",
            "tz = sxz * nx + syz * ny + szz * nz",
            "tn = tx * nx + ty * ny + tz * nz",
            "t1 = tx * ax + ty * ay + tz * az",
            "t2 = tx * bx + ty * by + tz * bz",
            f"m = effective_traction({eff_args}) - lp{strength}",
            "if front[b] != 0:",
            "    for i in range(3):",
            "        if von[b, i] != 0:",
            "            vn = tvert[b, i, 0]; v1 = tvert[b, i, 1]; v2 = tvert[b, i, 2]",
            f"            mv = effective_traction({eff_args.replace('tn, t1, t2', 'vn, v1, v2')}) - lp{strength}",
            "            if mv > m:",
            "                m = mv; tn = vn; t1 = v1; t2 = v2",
            "margin[b] = m",
            "tloc[b, 0] = tn; tloc[b, 1] = t1; tloc[b, 2] = t2",
            "if m >= 0.0:",
            "    n_over += 1",
        ]
        body += ["    " + x for x in per]
        body.append("return n_over")
        return "\n".join(L + ["    " + x if x else "" for x in body])

    def cohesive_forces(self):
        law = self.law
        L = ["@nb.njit(parallel=True, cache=True, error_model='numpy')",
             "def cohesive_forces(X, u, node_of, corners, area, ids, params, pfield, state_old, state_new, fq, eb,",
             "                    want_energy):",
             '    """Per inserted face ids[k]: the law at its three node pairs, the new state, the owner-side',
             '    nodal forces fq[k] (9) and, when wanted, eb[k] = (recoverable, dissipated) energy (J)."""']
        body = self.param_unpack_scalar()
        body += ["for k in nb.prange(ids.shape[0]):", "    b = ids[k]"]
        per = self.param_unpack_field()
        per += [f"q{i} = node_of[corners[b, 0, {i}]]; p{i} = node_of[corners[b, 1, {i}]]" for i in range(3)]
        if not law.frame_free:
            per += self.frame(("q0", "q1", "q2"), ("p0", "p1", "p2"))
        for i in range(3):
            per += [f"dx{i} = u[0, p{i}] - u[0, q{i}]", f"dy{i} = u[1, p{i}] - u[1, q{i}]",
                    f"dz{i} = u[2, p{i}] - u[2, q{i}]"]
            per += self.evaluate(i, "state_old")
            per += [f"state_new[{j}, {i}, b] = r{i}[{3 + j}]" for j in range(self.ns)]
        if self.lumped:
            per.append("w = area[b] / 3.0")
            for i in range(3):
                per.append(f"fq[k, {3 * i}] = w * tx{i}; fq[k, {3 * i + 1}] = w * ty{i}; fq[k, {3 * i + 2}] = w * tz{i}")
        else:
            per.append("c = area[b] / 12.0")
            per.append("sx = tx0 + tx1 + tx2; sy = ty0 + ty1 + ty2; sz = tz0 + tz1 + tz2")
            for i in range(3):
                per.append(f"fq[k, {3 * i}] = c * (sx + tx{i}); fq[k, {3 * i + 1}] = c * (sy + ty{i}); "
                           f"fq[k, {3 * i + 2}] = c * (sz + tz{i})")
        per.append("if want_energy:")
        if law.energy is None:
            per.append("    eb[k, 0] = 0.5 * (" + " + ".join(
                f"fq[k, {3 * i}] * dx{i} + fq[k, {3 * i + 1}] * dy{i} + fq[k, {3 * i + 2}] * dz{i}"
                for i in range(3)) + ")")
            per.append("    eb[k, 1] = 0.0")
        else:
            per.append("    w3 = area[b] / 3.0")
            for i in range(3):
                per.append(f"    en{i} = law_energy({self.energy_args(i)})")
            per.append("    eb[k, 0] = w3 * (en0[0] + en1[0] + en2[0])")
            per.append("    eb[k, 1] = w3 * (en0[1] + en1[1] + en2[1])")
        body += ["    " + x for x in per]
        return "\n".join(L + ["    " + x if x else "" for x in body])

    def body(self):
        if not self.law.extrinsic:  # an intrinsic law on pre-designated faces: nothing to check
            return self.cohesive_forces() + "\n"
        return self.check_faces() + "\n\n\n" + self.cohesive_forces() + "\n"


def face_kernel_module(law, field_parameters: tuple[str, ...] = ()):
    """The imported generated module of a law on faces: ``check_faces`` (extrinsic laws) and
    ``cohesive_forces``."""
    spec = KernelSpec(law=law, field_parameters=tuple(field_parameters))
    functions = (("effective_traction", law.effective_traction),) if law.extrinsic else ()
    return law_module(spec, _FaceGen(spec).body(), "face_kernel", functions=functions)


__all__ = ["scatter_face_forces", "face_kernel_module"]
