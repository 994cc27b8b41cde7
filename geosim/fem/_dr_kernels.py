"""Numba kernels of the dynamic-relaxation step (paper eqs. 16-26) and the nodal gather.

DOF status codes in ``status`` (n, 3) uint8: 0 inactive (no mass, frozen), 1 free,
2 prescribed (moved to ``u_presc`` in one step, then held).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

INACTIVE = 0
FREE = 1
PRESCRIBED = 2


@njit(cache=True, inline="always")
def _slot_sum(f2, ptr, slots, n):
    """Sum of the rows f2[slots[p]] for p in ptr[n] .. ptr[n+1]-1, in that order."""
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    for p in range(ptr[n], ptr[n + 1]):
        sl = slots[p]
        s0 += f2[sl, 0]
        s1 += f2[sl, 1]
        s2 += f2[sl, 2]
    return s0, s1, s2


@njit(parallel=True, cache=True)
def gather(fe, ptr, slots, out, accumulate):
    """out[n] (+)= sum of fe[e, a] over the element slots (e*k + a) incident to node n.

    fe : (n_elem, k, 3) float64, C-contiguous; ptr : (n_nodes + 1,) int64; slots :
    (n_elem*k,) int64 (CSR); out : (n_nodes, 3) float64. One writer per node, fixed
    summation order: reproducible.
    """
    f2 = fe.reshape((fe.shape[0] * fe.shape[1], 3))  # slot e*k + a is row e*k + a
    for n in prange(out.shape[0]):
        s0, s1, s2 = _slot_sum(f2, ptr, slots, n)
        if accumulate:
            out[n, 0] += s0
            out[n, 1] += s1
            out[n, 2] += s2
        else:
            out[n, 0] = s0
            out[n, 1] = s1
            out[n, 2] = s2


@njit(parallel=True, cache=True)
def gather_forces(fe, ptr, slots, sf, sptr, sslots, sm, rptr, rslots, out_f, out_m):
    """The nodal forces and moments of one FE step, :func:`gather` three times in one call.

    out_f[n] = sum of the hex slots of node n, plus the sum of its shell slots (added
    after, as ``gather(fe, ..., False)`` then ``gather(sf, ..., True)`` do); out_m[r] = sum
    of the shell moment slots of rotation row r. fe : (n_hex, 8, 3), sf, sm : (n_shell, 4,
    3), C-contiguous; ptr, sptr : (n_nodes + 1,), rptr : (n_rot + 1,) int64 with their slots.
    """
    f2 = fe.reshape((fe.shape[0] * fe.shape[1], 3))
    s2 = sf.reshape((sf.shape[0] * sf.shape[1], 3))
    m2 = sm.reshape((sm.shape[0] * sm.shape[1], 3))
    nn = out_f.shape[0]
    nr = out_m.shape[0]
    for j in prange(nn + nr):
        if j < nn:
            a0, a1, a2 = _slot_sum(f2, ptr, slots, j)
            b0, b1, b2 = _slot_sum(s2, sptr, sslots, j)
            out_f[j, 0] = a0
            out_f[j, 1] = a1
            out_f[j, 2] = a2
            out_f[j, 0] += b0
            out_f[j, 1] += b1
            out_f[j, 2] += b2
        else:
            r = j - nn
            c0, c1, c2 = _slot_sum(m2, rptr, rslots, r)
            out_m[r, 0] = c0
            out_m[r, 1] = c1
            out_m[r, 2] = c2


@njit(cache=True)
def rayleigh_terms(v, f_now, f_prev, mass, status):
    """Numerator and denominator of the Rayleigh quotient, paper eqs. 23-24.

    With the nonlinear lumped stiffness S_ii = (F_i^n - F_i^{n-1}) / (dt v_i^{n-1/2})
    (eq. 24), v^T S v = v . (F^n - F^{n-1}) / dt; returns (v . dF, v^T M v) over free DOFs.
    """
    num = 0.0
    den = 0.0
    n, d = v.shape
    for i in range(n):
        for j in range(d):
            if status[i, j] == FREE:
                vi = v[i, j]
                num += vi * (f_now[i, j] - f_prev[i, j])
                den += mass[i, j] * vi * vi
    return num, den


@njit(cache=True)
def central_difference(x, v, f_int, f_ext, mass, status, presc, dt, c):
    """Damped central-difference update, paper eqs. 25-26, in place.

    v^{n+1/2} = (2 - dt c)/(2 + dt c) v^{n-1/2} + 2 dt/(2 + dt c) M^-1 (P^n - F^n),
    x^{n+1} = x^n + dt v^{n+1/2}; prescribed DOFs move to ``presc``; inactive ones stay.

    Returns
    -------
    (r2, p2, reac2, ke)
        Squared norm of the out-of-balance force P - F over free DOFs, of P over free
        DOFs, of the reactions F - P at prescribed DOFs, and the kinetic energy
        (1/2) v^T M v over free DOFs after the update.
    """
    a = (2.0 - dt * c) / (2.0 + dt * c)
    b = 2.0 * dt / (2.0 + dt * c)
    r2 = 0.0
    p2 = 0.0
    q2 = 0.0
    ke = 0.0
    n, d = x.shape
    for i in range(n):
        for j in range(d):
            st = status[i, j]
            r = f_ext[i, j] - f_int[i, j]
            if st == FREE:
                vn = a * v[i, j] + b * r / mass[i, j]
                v[i, j] = vn
                x[i, j] += dt * vn
                r2 += r * r
                p2 += f_ext[i, j] * f_ext[i, j]
                ke += 0.5 * mass[i, j] * vn * vn
            elif st == PRESCRIBED:
                q2 += r * r
                v[i, j] = (presc[i, j] - x[i, j]) / dt
                x[i, j] = presc[i, j]
            else:
                v[i, j] = 0.0
    return r2, p2, q2, ke


@njit(cache=True)
def assemble_nodal(vals, conn, active, out):
    """out[conn[e, a]] += vals[e, a] over active elements (setup-time assembly, serial)."""
    for e in range(conn.shape[0]):
        if not active[e]:
            continue
        for a in range(conn.shape[1]):
            n = conn[e, a]
            for j in range(out.shape[1]):
                out[n, j] += vals[e, a, j]


def incidence(conn: np.ndarray, n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Node -> element-slot CSR (ptr (n_nodes+1,), slots (n_elem*k,)) in element order."""
    k = conn.shape[1] if conn.ndim == 2 else 0
    flat = conn.reshape(-1)
    order = np.argsort(flat, kind="stable").astype(np.int64)
    counts = np.bincount(flat, minlength=n_nodes)
    ptr = np.zeros(n_nodes + 1, dtype=np.int64)
    np.cumsum(counts, out=ptr[1:])
    del k
    return ptr, np.ascontiguousarray(order)
