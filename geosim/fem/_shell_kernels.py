"""Numba kernels of the Belytschko-Tsay 4-node shell (small-displacement form).

Belytschko, Lin & Tsay (1984), the paper's ref. 4: one-point quadrature in the plane,
Mindlin kinematics, 6 DOF per node (3 translations, 3 rotations), ``n_ip`` Gauss points
through the thickness. The local frame is the element's: e3 along the cross product of the
diagonals, e1 along the edge 1-2 projected, e2 = e3 x e1. Kinematics at height z:

    u(z) = u + z theta_y,  v(z) = v - z theta_x,  w(z) = w

so the membrane strains are e = (B1.u, B2.v, B2.u + B1.v), the curvatures
k = (B1.theta_y, -B2.theta_x, B2.theta_y - B1.theta_x), eps(z) = e + z k, and the transverse
shears g_xz = B1.w + mean(theta_y), g_yz = B2.w - mean(theta_x) (shear factor 5/6).
Warping correction (Belytschko, Wong & Chiang 1992): nodes lie ``z_a`` off the flat
projected element and are tied to it by rigid offsets (u_P = u - z_a theta_y,
v_P = v + z_a theta_x). Hourglass: physical stiffness of the assumed linear strain of the
xi*eta mode for membrane and bending; for w an assumed transverse shear linear across
the element (MITC4-like on rectangles), which leaves a pure twist free. Drilling: a penalty spring
tying theta_z to the in-plane rotation 1/2 (dv/dx - du/dy).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

XI4 = np.array([-1.0, 1.0, 1.0, -1.0])
ETA4 = np.array([-1.0, -1.0, 1.0, 1.0])
HG4 = np.array([1.0, -1.0, 1.0, -1.0])
SHEAR_FACTOR = 5.0 / 6.0
WORK = 32
N_RES = 8  # N_xx, N_yy, N_xy, M_xx, M_yy, M_xy, Q_x, Q_y


@njit(parallel=True, cache=True)
def shell_geometry(x, conn, out_frame, out_xl, out_b, out_area, out_gam, out_half):
    """Local frames, local nodal coordinates, centroid gradients, area, hourglass vector.

    out_frame (s, 3, 3) rows e1, e2, e3; out_xl (s, 4, 3) local coordinates about the
    centroid (third = warping offset z_a); out_b (s, 2, 4) dN/dx, dN/dy at the centroid;
    out_area (s,); out_gam (s, 4) gamma = (h - (h.x) B1 - (h.y) B2)/4; out_half (s, 2).
    """
    ns = conn.shape[0]
    for s in prange(ns):
        c = conn[s]
        d1 = np.empty(3)
        d2 = np.empty(3)
        for i in range(3):
            d1[i] = x[c[2], i] - x[c[0], i]
            d2[i] = x[c[3], i] - x[c[1], i]
        e3 = np.array([d1[1] * d2[2] - d1[2] * d2[1], d1[2] * d2[0] - d1[0] * d2[2],
                       d1[0] * d2[1] - d1[1] * d2[0]])
        l3 = math.sqrt(e3[0] ** 2 + e3[1] ** 2 + e3[2] ** 2)
        if l3 == 0.0:
            out_area[s] = 0.0
            continue
        e3 /= l3
        r = np.empty(3)
        for i in range(3):
            r[i] = x[c[1], i] - x[c[0], i]
        dd = r[0] * e3[0] + r[1] * e3[1] + r[2] * e3[2]
        e1 = r - dd * e3
        e1 /= math.sqrt(e1[0] ** 2 + e1[1] ** 2 + e1[2] ** 2)
        e2 = np.array([e3[1] * e1[2] - e3[2] * e1[1], e3[2] * e1[0] - e3[0] * e1[2],
                       e3[0] * e1[1] - e3[1] * e1[0]])
        for i in range(3):
            out_frame[s, 0, i] = e1[i]
            out_frame[s, 1, i] = e2[i]
            out_frame[s, 2, i] = e3[i]
        xc = np.zeros(3)
        for a in range(4):
            for i in range(3):
                xc[i] += 0.25 * x[c[a], i]
        for a in range(4):
            for k in range(3):
                acc = 0.0
                for i in range(3):
                    acc += out_frame[s, k, i] * (x[c[a], i] - xc[i])
                out_xl[s, a, k] = acc
        xl = out_xl[s]
        area = 0.5 * ((xl[2, 0] - xl[0, 0]) * (xl[3, 1] - xl[1, 1])
                      - (xl[3, 0] - xl[1, 0]) * (xl[2, 1] - xl[0, 1]))
        out_area[s] = area
        if area <= 0.0:
            continue
        y = xl[:, 1]
        xx = xl[:, 0]
        f = 1.0 / (2.0 * area)
        out_b[s, 0, 0] = f * (y[1] - y[3])
        out_b[s, 0, 1] = f * (y[2] - y[0])
        out_b[s, 0, 2] = f * (y[3] - y[1])
        out_b[s, 0, 3] = f * (y[0] - y[2])
        out_b[s, 1, 0] = f * (xx[3] - xx[1])
        out_b[s, 1, 1] = f * (xx[0] - xx[2])
        out_b[s, 1, 2] = f * (xx[1] - xx[3])
        out_b[s, 1, 3] = f * (xx[2] - xx[0])
        hx = 0.0
        hy = 0.0
        for a in range(4):
            hx += HG4[a] * xx[a]
            hy += HG4[a] * y[a]
        for a in range(4):
            out_gam[s, a] = 0.25 * (HG4[a] - hx * out_b[s, 0, a] - hy * out_b[s, 1, a])
        jx0 = 0.0
        jx1 = 0.0
        jy0 = 0.0
        jy1 = 0.0
        for a in range(4):
            jx0 += 0.25 * XI4[a] * xx[a]
            jx1 += 0.25 * XI4[a] * y[a]
            jy0 += 0.25 * ETA4[a] * xx[a]
            jy1 += 0.25 * ETA4[a] * y[a]
        out_half[s, 0] = math.sqrt(jx0 * jx0 + jx1 * jx1)
        out_half[s, 1] = math.sqrt(jy0 * jy0 + jy1 * jy1)


@njit(cache=True)
def shell_point_update(kind, sp, d0, d1, d2, d3, d4, E, nu):
    """Stress update at one thickness point (the pluggable part of the shell), in place.

    sp (5,) = (s_xx, s_yy, s_xy, s_xz, s_yz) in the element frame, Pa; d0..d4 the strain
    increments (engineering shears). Elastic plane stress with transverse shear
    (factor 5/6) for every kind today; a plastic lining law adds a branch on ``kind``.
    """
    G = E / (2.0 * (1.0 + nu))
    q = E / (1.0 - nu * nu)
    sp[0] += q * (d0 + nu * d1)
    sp[1] += q * (nu * d0 + d1)
    sp[2] += G * d2
    sp[3] += SHEAR_FACTOR * G * d3
    sp[4] += SHEAR_FACTOR * G * d4
    _ = kind


@njit(cache=True)
def _shell_element(ul, E, nu, t, xl, b, area, gam, half, zg, wg, hg_scale, drill,
                   stress, strain, res, fl, update):
    """Local nodal forces fl (4, 6) of one element from local DOFs ul (4, 6).

    ul[a] = (u, v, w, theta_x, theta_y, theta_z) in the element frame. ``stress`` and
    ``strain`` (n_ip, 5) hold (xx, yy, xy, xz, yz) per thickness point and are updated
    incrementally when ``update``; ``res`` (8,) receives N, M, Q per unit length.
    """
    G = E / (2.0 * (1.0 + nu))
    # projected (warping-corrected) in-plane displacements
    em0 = 0.0
    em1 = 0.0
    em2 = 0.0
    k0 = 0.0
    k1 = 0.0
    k2 = 0.0
    gxz = 0.0
    gyz = 0.0
    for a in range(4):
        za = xl[a, 2]
        up = ul[a, 0] - za * ul[a, 4]
        vp = ul[a, 1] + za * ul[a, 3]
        b1 = b[0, a]
        b2 = b[1, a]
        em0 += b1 * up
        em1 += b2 * vp
        em2 += b2 * up + b1 * vp
        k0 += b1 * ul[a, 4]
        k1 -= b2 * ul[a, 3]
        k2 += b2 * ul[a, 4] - b1 * ul[a, 3]
        gxz += b1 * ul[a, 2] + 0.25 * ul[a, 4]
        gyz += b2 * ul[a, 2] - 0.25 * ul[a, 3]
    for i in range(N_RES):
        res[i] = 0.0
    ht = 0.5 * t
    for ip in range(zg.shape[0]):
        z = ht * zg[ip]
        wz = ht * wg[ip]
        e0 = em0 + z * k0
        e1 = em1 + z * k1
        e2 = em2 + z * k2
        sp = stress[ip]
        st = strain[ip]
        if update:
            d0 = e0 - st[0]
            d1 = e1 - st[1]
            d2 = e2 - st[2]
            d3 = gxz - st[3]
            d4 = gyz - st[4]
            shell_point_update(0, sp, d0, d1, d2, d3, d4, E, nu)
            st[0] = e0
            st[1] = e1
            st[2] = e2
            st[3] = gxz
            st[4] = gyz
        res[0] += wz * sp[0]
        res[1] += wz * sp[1]
        res[2] += wz * sp[2]
        res[3] += wz * z * sp[0]
        res[4] += wz * z * sp[1]
        res[5] += wz * z * sp[2]
        res[6] += wz * sp[3]
        res[7] += wz * sp[4]
    nxx, nyy, nxy, mxx, myy, mxy, qx, qy = res[0], res[1], res[2], res[3], res[4], res[5], res[6], res[7]
    for a in range(4):
        b1 = b[0, a]
        b2 = b[1, a]
        fx = area * (nxx * b1 + nxy * b2)
        fy = area * (nyy * b2 + nxy * b1)
        fl[a, 0] = fx
        fl[a, 1] = fy
        fl[a, 2] = area * (qx * b1 + qy * b2)
        fl[a, 3] = area * (-myy * b2 - mxy * b1 - 0.25 * qy)
        fl[a, 4] = area * (mxx * b1 + mxy * b2 + 0.25 * qx)
        fl[a, 5] = 0.0
    # hourglass (elastic, generalised displacements q = gamma . u)
    if hg_scale > 0.0:
        a_ = half[0]
        b_ = half[1]
        a3 = hg_scale * area / 3.0
        dben = E * t * t * t / (12.0 * (1.0 - nu * nu))
        ku = a3 * E * t / (a_ * a_)
        kv = a3 * E * t / (b_ * b_)
        kty = a3 * dben / (a_ * a_)
        ktx = a3 * dben / (b_ * b_)
        ks = a3 * SHEAR_FACTOR * G * t
        qu = 0.0
        qv = 0.0
        qw = 0.0
        qtx = 0.0
        qty = 0.0
        dtyy = 0.0
        dtxx = 0.0
        for a in range(4):
            za = xl[a, 2]
            qu += gam[a] * (ul[a, 0] - za * ul[a, 4])
            qv += gam[a] * (ul[a, 1] + za * ul[a, 3])
            qw += gam[a] * ul[a, 2]
            qtx += gam[a] * ul[a, 3]
            qty += gam[a] * ul[a, 4]
            dtyy += b[1, a] * ul[a, 4]
            dtxx += b[0, a] * ul[a, 3]
        # assumed transverse shear linear across the element (as MITC4 on a rectangle):
        # g_xz = g0 + eta g1, g1 = b (w_,xy + theta_y,y); g_yz = g0' + xi g2,
        # g2 = a (w_,xy - theta_x,x), w_,xy = q_w/(a b); zero for a pure twist.
        g1 = qw / a_ + b_ * dtyy
        g2 = qw / b_ - a_ * dtxx
        for a in range(4):
            fl[a, 0] += ku * qu * gam[a]
            fl[a, 1] += kv * qv * gam[a]
            fl[a, 2] += ks * (g1 / a_ + g2 / b_) * gam[a]
            fl[a, 3] += ktx * qtx * gam[a] - ks * g2 * a_ * b[0, a]
            fl[a, 4] += kty * qty * gam[a] + ks * g1 * b_ * b[1, a]
    # drilling penalty
    if drill > 0.0:
        kd = drill * G * t * area
        om = 0.0
        for a in range(4):
            za = xl[a, 2]
            up = ul[a, 0] - za * ul[a, 4]
            vp = ul[a, 1] + za * ul[a, 3]
            om += 0.5 * (b[0, a] * vp - b[1, a] * up)
        ssum = 0.0
        for a in range(4):
            d = ul[a, 5] - om
            fl[a, 5] += kd * d
            ssum += d
        for a in range(4):
            fl[a, 0] += 0.5 * kd * ssum * b[1, a]
            fl[a, 1] -= 0.5 * kd * ssum * b[0, a]
    # warping offsets back to the nodes: m_x += z f_y, m_y -= z f_x
    for a in range(4):
        za = xl[a, 2]
        fl[a, 3] += za * fl[a, 1]
        fl[a, 4] -= za * fl[a, 0]


@njit(parallel=True, cache=True)
def shell_forces(u, rot, conn, rconn, active, mat, Em, num, thick, frame, xl, b, area, gam,
                 half, zg, wg, hg_scale, drill, ref, stress, strain, res, work_u, work_f, out_f,
                 out_m):
    """Global nodal forces out_f (s, 4, 3) and moments out_m (s, 4, 3) of every shell.

    u : (n_nodes, 3) m; rot : (n_rot, 3) rad, indexed by rconn (s, 4); ref : (s, 4, 6) the
    displacements and rotations (global) of each shell's nodes when it was switched on: the
    element deforms by u - ref, so every part of its response (membrane, bending, shear,
    hourglass, drilling) starts from zero at activation; stress, strain :
    (s, n_ip, 5); res : (s, 8) stress resultants per unit length in the local frame
    (N in N/m, M in N m/m, Q in N/m); work_u, work_f : (s, 4, 6) scratch.
    """
    ns = conn.shape[0]
    for s in prange(ns):
        for a in range(4):
            for i in range(3):
                out_f[s, a, i] = 0.0
                out_m[s, a, i] = 0.0
        if not active[s]:
            continue
        ul = work_u[s]
        fl = work_f[s]
        R = frame[s]
        for a in range(4):
            n = conn[s, a]
            r = rconn[s, a]
            d0 = u[n, 0] - ref[s, a, 0]
            d1 = u[n, 1] - ref[s, a, 1]
            d2 = u[n, 2] - ref[s, a, 2]
            r0 = rot[r, 0] - ref[s, a, 3]
            r1 = rot[r, 1] - ref[s, a, 4]
            r2 = rot[r, 2] - ref[s, a, 5]
            for k in range(3):
                ul[a, k] = R[k, 0] * d0 + R[k, 1] * d1 + R[k, 2] * d2
                ul[a, 3 + k] = R[k, 0] * r0 + R[k, 1] * r1 + R[k, 2] * r2
        m = mat[s]
        _shell_element(ul, Em[m], num[m], thick[s], xl[s], b[s], area[s], gam[s], half[s],
                       zg, wg, hg_scale, drill, stress[s], strain[s], res[s], fl, True)
        for a in range(4):
            for i in range(3):
                out_f[s, a, i] = R[0, i] * fl[a, 0] + R[1, i] * fl[a, 1] + R[2, i] * fl[a, 2]
                out_m[s, a, i] = R[0, i] * fl[a, 3] + R[1, i] * fl[a, 4] + R[2, i] * fl[a, 5]


@njit(parallel=True, cache=True)
def shell_stiffness_rows(conn, mat, Em, num, thick, frame, xl, b, area, gam, half, zg, wg,
                         hg_scale, drill, out_rows, out_diag):
    """Row sums sum_j |K_ij| and diagonals of the elastic shell stiffness, (s, 4, 6), global DOFs."""
    ns = conn.shape[0]
    nip = zg.shape[0]
    for s in prange(ns):
        ul = np.zeros((4, 6))
        fl = np.zeros((4, 6))
        st = np.zeros((nip, 5))
        sn = np.zeros((nip, 5))
        res = np.zeros(N_RES)
        R = frame[s]
        m = mat[s]
        for a in range(4):
            for k in range(6):
                out_rows[s, a, k] = 0.0
        for j in range(24):
            aj = j // 6
            kj = j % 6
            for a in range(4):
                for k in range(6):
                    ul[a, k] = 0.0
            # unit global DOF (aj, kj) -> local components
            off = 3 if kj >= 3 else 0
            for k in range(3):
                ul[aj, off + k] = R[k, kj - off]
            st[:, :] = 0.0
            sn[:, :] = 0.0
            _shell_element(ul, Em[m], num[m], thick[s], xl[s], b[s], area[s], gam[s], half[s],
                           zg, wg, hg_scale, drill, st, sn, res, fl, True)
            for a in range(4):
                for k in range(6):
                    off2 = 3 if k >= 3 else 0
                    i = k - off2
                    g = R[0, i] * fl[a, off2] + R[1, i] * fl[a, off2 + 1] + R[2, i] * fl[a, off2 + 2]
                    out_rows[s, a, k] += abs(g)
                    if a == aj and k == kj:
                        out_diag[s, a, k] = g
