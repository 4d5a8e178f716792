"""Where the fused step's time goes: its stages timed one at a time over a whole mesh, 1 thread.

Used by bench_step.py (a table in docs/performance.md). Each stage runs the engine's own block
functions (``kernels.fused``) block after block over all tets, so a stage streams its arrays
from memory as it would inside the step (except the scratch forces, which here are a full-size
array rather than a block in cache):

- element, co-rotated / small strain: the tets' own forces (``element_stage``);
- bonds: each tet's side of its bonds added to the forces, partners gathered (``bond_stage``);
- gather only: the same 36 partner values per tet copied into a block scratch, nothing else;
- update: the two half kicks and the drift (``update_stage``);
- the whole fused step (``fused.sweep``) for comparison.

All on the rows the fused step sweeps: padded where the mesh's own would crowd the cache sets
(``fused.slot_stride``).
"""
from __future__ import annotations

import time

import numba as nb
import numpy as np

from gdem_fracture.kernels.fused import BLOCK, bond_stage, element_stage, sweep, update_stage


@nb.njit(cache=True)
def _element_all(u, f, grad, volume, lam, mu, corotational):
    T = volume.shape[0]
    S = u.shape[1] // 4  # the row length: T, or the fused step's padded one
    U = u.reshape((3, 4, S))
    F = f.reshape((3, 4, S))
    for lo in range(0, T, BLOCK):
        hi = min(T, lo + BLOCK)
        element_stage(U[0, 0, lo:hi], U[1, 0, lo:hi], U[2, 0, lo:hi], U[0, 1, lo:hi], U[1, 1, lo:hi],
                      U[2, 1, lo:hi], U[0, 2, lo:hi], U[1, 2, lo:hi], U[2, 2, lo:hi], U[0, 3, lo:hi],
                      U[1, 3, lo:hi], U[2, 3, lo:hi],
                      F[0, 0, lo:hi], F[1, 0, lo:hi], F[2, 0, lo:hi], F[0, 1, lo:hi], F[1, 1, lo:hi],
                      F[2, 1, lo:hi], F[0, 2, lo:hi], F[1, 2, lo:hi], F[2, 2, lo:hi], F[0, 3, lo:hi],
                      F[1, 3, lo:hi], F[2, 3, lo:hi],
                      grad[0, lo:hi], grad[1, lo:hi], grad[2, lo:hi], grad[3, lo:hi], grad[4, lo:hi],
                      grad[5, lo:hi], grad[6, lo:hi], grad[7, lo:hi], grad[8, lo:hi], volume[lo:hi], lam, mu,
                      corotational)


@nb.njit(cache=True)
def _bonds_all(u, f, grad, volume, pfix, K, lumped):
    T = volume.shape[0]
    S = u.shape[1] // 4  # the row length: T, or the fused step's padded one
    U = u.reshape((3, 4, S))
    F = f.reshape((3, 4, S))
    for lo in range(0, T, BLOCK):
        hi = min(T, lo + BLOCK)
        bond_stage(u[0], u[1], u[2],
                   U[0, 0, lo:hi], U[1, 0, lo:hi], U[2, 0, lo:hi], U[0, 1, lo:hi], U[1, 1, lo:hi],
                   U[2, 1, lo:hi], U[0, 2, lo:hi], U[1, 2, lo:hi], U[2, 2, lo:hi], U[0, 3, lo:hi],
                   U[1, 3, lo:hi], U[2, 3, lo:hi],
                   F[0, 0, lo:hi], F[1, 0, lo:hi], F[2, 0, lo:hi], F[0, 1, lo:hi], F[1, 1, lo:hi],
                   F[2, 1, lo:hi], F[0, 2, lo:hi], F[1, 2, lo:hi], F[2, 2, lo:hi], F[0, 3, lo:hi],
                   F[1, 3, lo:hi], F[2, 3, lo:hi],
                   grad[0, lo:hi], grad[1, lo:hi], grad[2, lo:hi], grad[3, lo:hi], grad[4, lo:hi],
                   grad[5, lo:hi], grad[6, lo:hi], grad[7, lo:hi], grad[8, lo:hi], volume[lo:hi],
                   pfix[0, lo:hi], pfix[1, lo:hi], pfix[2, lo:hi], pfix[3, lo:hi], pfix[4, lo:hi],
                   pfix[5, lo:hi], pfix[6, lo:hi], pfix[7, lo:hi], pfix[8, lo:hi], pfix[9, lo:hi],
                   pfix[10, lo:hi], pfix[11, lo:hi], K, lumped)


@nb.njit(cache=True, error_model="numpy", boundscheck=False, _noalias=True)
def _gather_block(ux, uy, uz, pk, ox, oy, oz):
    for t in range(pk.shape[0]):
        p = pk[t]
        ox[t] = ux[p]
        oy[t] = uy[p]
        oz[t] = uz[p]


@nb.njit(cache=True)
def _gather_all(u, pfix, scratch):
    T = pfix.shape[1]
    for lo in range(0, T, BLOCK):
        hi = min(T, lo + BLOCK)
        n = hi - lo
        for k in range(12):
            _gather_block(u[0], u[1], u[2], pfix[k, lo:hi], scratch[3 * k, :n], scratch[3 * k + 1, :n],
                          scratch[3 * k + 2, :n])


@nb.njit(cache=True)
def _update_all(u, u_next, v, f, inv_m4, h, dt):
    T = inv_m4.shape[1]
    S = u.shape[1] // 4
    U = u.reshape((3, 4, S))
    W = u_next.reshape((3, 4, S))
    V = v.reshape((3, 4, S))
    F = f.reshape((3, 4, S))
    four = inv_m4.shape[0] == 4
    r1 = 1 if four else 0
    r2 = 2 if four else 0
    r3 = 3 if four else 0
    for lo in range(0, T, BLOCK):
        hi = min(T, lo + BLOCK)
        update_stage(U[0, 0, lo:hi], U[1, 0, lo:hi], U[2, 0, lo:hi], U[0, 1, lo:hi], U[1, 1, lo:hi],
                     U[2, 1, lo:hi], U[0, 2, lo:hi], U[1, 2, lo:hi], U[2, 2, lo:hi], U[0, 3, lo:hi],
                     U[1, 3, lo:hi], U[2, 3, lo:hi],
                     V[0, 0, lo:hi], V[1, 0, lo:hi], V[2, 0, lo:hi], V[0, 1, lo:hi], V[1, 1, lo:hi],
                     V[2, 1, lo:hi], V[0, 2, lo:hi], V[1, 2, lo:hi], V[2, 2, lo:hi], V[0, 3, lo:hi],
                     V[1, 3, lo:hi], V[2, 3, lo:hi],
                     W[0, 0, lo:hi], W[1, 0, lo:hi], W[2, 0, lo:hi], W[0, 1, lo:hi], W[1, 1, lo:hi],
                     W[2, 1, lo:hi], W[0, 2, lo:hi], W[1, 2, lo:hi], W[2, 2, lo:hi], W[0, 3, lo:hi],
                     W[1, 3, lo:hi], W[2, 3, lo:hi],
                     F[0, 0, lo:hi], F[1, 0, lo:hi], F[2, 0, lo:hi], F[0, 1, lo:hi], F[1, 1, lo:hi],
                     F[2, 1, lo:hi], F[0, 2, lo:hi], F[1, 2, lo:hi], F[2, 2, lo:hi], F[0, 3, lo:hi],
                     F[1, 3, lo:hi], F[2, 3, lo:hi],
                     inv_m4[0, lo:hi], inv_m4[r1, lo:hi], inv_m4[r2, lo:hi], inv_m4[r3, lo:hi], h, dt)


STAGES = ("element co-rotated", "element small strain", "bonds", "gather only", "update", "whole fused step")


def measure(system, stepper, u, v, dt: float, rounds: int = 5) -> dict:
    """Median CPU ns per tet of each stage over the whole mesh, on the calling thread (1 thread:
    the drivers are serial loops). ``stepper``: the system's FusedStepper; u, v are not changed."""
    g = system.geometry
    T = system.n_tets
    S = stepper.stride  # the rows the fused step sweeps (padded where the mesh's own would crowd the caches)
    uu, vv = (np.zeros((3, 4, S)) for _ in range(2))
    uu[:, :, :T] = u.reshape(3, 4, T)
    vv[:, :, :T] = v.reshape(3, 4, T)
    uu, vv = uu.reshape(3, 4 * S), vv.reshape(3, 4 * S)
    f = np.zeros_like(uu)
    w = np.empty_like(uu)
    scratch = np.empty((36, BLOCK))
    pfix = system._pfix if S == T else stepper._pfix_wide
    h = 0.5 * dt
    run = {
        "element co-rotated": lambda: _element_all(uu, f, g.grad, g.volume, system.lam, system.mu, True),
        "element small strain": lambda: _element_all(uu, f, g.grad, g.volume, system.lam, system.mu, False),
        "bonds": lambda: _bonds_all(uu, f, g.grad, g.volume, pfix, stepper.K, stepper.lumped),
        "gather only": lambda: _gather_all(uu, pfix, scratch),
        "update": lambda: _update_all(uu, w, vv, f, stepper.inv_m4, h, 0.0),  # dt 0: v, w bounded
        "whole fused step": lambda: sweep(uu, w, vv, g.grad, g.volume, pfix, stepper.inv_m4, system.lam, system.mu,
                                          system.corotational, stepper.K, stepper.lumped, h, 0.0),
    }
    reps = max(3, int(2e6 // T))
    out = {}
    for name in STAGES:
        fn = run[name]
        fn()  # compile / warm
        samples = []
        for _ in range(rounds):
            c0 = time.thread_time()
            for _ in range(reps):
                fn()
            samples.append((time.thread_time() - c0) / reps / T * 1e9)
        out[name] = float(np.median(samples))
    return out
