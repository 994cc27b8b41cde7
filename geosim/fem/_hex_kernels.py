"""Numba kernels of the 8-node hexahedron (small strain).

Node order gmsh/VTK. Reference coordinates of node a: ``XI[a]`` in {-1, 1}^3.
Two integrations:

* one-point: uniform gradient ``b_a = (1/V) int dN_a/dx dV`` (Flanagan & Belytschko 1981),
  exact volume, and a stiffness-type hourglass resistance on the generalised hourglass
  displacements ``q = (1/8) gamma . u`` with the gamma projection (Belytschko et al. 1984);
  its stiffness is the "physical" one of an assumed linear strain field in the element's
  local frame (Belytschko & Bindeman 1993): normal strains and only those shears that are
  linear in the coordinate normal to their plane, plane-stress moduli for the normal pairs.
  It is exact in pure bending of a rectangular element and free of volumetric locking.
* 2x2x2 Gauss with B-bar (mean dilatation, selective reduced): the accuracy reference.
* incompatible modes (Wilson et al. 1973, with the Taylor, Beresford & Wilson 1976
  correction), linear elastic only: three bubble modes (1 - xi^2), (1 - eta^2), (1 - zeta^2)
  per displacement component, condensed once per element into a 24x24 stiffness.

Scratch rows ``work[e]`` (``WORK`` float64) avoid any allocation in the loop.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from geosim.fem._mat_kernels import MOHR_COULOMB, W_SIZE, elastic_update, stress_update

XI = np.array(
    [[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
     [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], dtype=np.float64
)
HG = np.ascontiguousarray(
    np.stack([XI[:, 0] * XI[:, 1], XI[:, 1] * XI[:, 2], XI[:, 2] * XI[:, 0],
              XI[:, 0] * XI[:, 1] * XI[:, 2]])
)  # (4, 8) hourglass base vectors: xi*eta, eta*zeta, zeta*xi, xi*eta*zeta
GP = 1.0 / math.sqrt(3.0)
WORK = W_SIZE + 60  # material scratch + ue (24) + q (12) + dU/dq (12) + 2 stresses (12)
O_UE = W_SIZE
O_Q = W_SIZE + 24
O_G = W_SIZE + 36
O_S = W_SIZE + 48
HG_FLOOR = 0.01  # smallest hourglass tangent ratio in a yielding element


@njit(cache=True)
def _dn_dxi(xi, eta, zeta, a):
    """Derivatives of N_a = (1 + xi xi_a)(1 + eta eta_a)(1 + zeta zeta_a)/8."""
    xa, ya, za = XI[a, 0], XI[a, 1], XI[a, 2]
    d0 = xa * (1 + eta * ya) * (1 + zeta * za) / 8.0
    d1 = ya * (1 + xi * xa) * (1 + zeta * za) / 8.0
    d2 = za * (1 + xi * xa) * (1 + eta * ya) / 8.0
    return d0, d1, d2


@njit(cache=True)
def _jac_at(x, conn_e, xi, eta, zeta, jac, dref):
    """Jacobian jac[i, j] = dx_i/dxi_j and the reference derivatives dref (8, 3)."""
    for i in range(3):
        for j in range(3):
            jac[i, j] = 0.0
    for a in range(8):
        d0, d1, d2 = _dn_dxi(xi, eta, zeta, a)
        dref[a, 0] = d0
        dref[a, 1] = d1
        dref[a, 2] = d2
        n = conn_e[a]
        for i in range(3):
            jac[i, 0] += x[n, i] * d0
            jac[i, 1] += x[n, i] * d1
            jac[i, 2] += x[n, i] * d2


@njit(cache=True)
def _inv_det3(j, inv):
    det = (j[0, 0] * (j[1, 1] * j[2, 2] - j[1, 2] * j[2, 1])
           - j[0, 1] * (j[1, 0] * j[2, 2] - j[1, 2] * j[2, 0])
           + j[0, 2] * (j[1, 0] * j[2, 1] - j[1, 1] * j[2, 0]))
    if det != 0.0:
        inv[0, 0] = (j[1, 1] * j[2, 2] - j[1, 2] * j[2, 1]) / det
        inv[0, 1] = (j[0, 2] * j[2, 1] - j[0, 1] * j[2, 2]) / det
        inv[0, 2] = (j[0, 1] * j[1, 2] - j[0, 2] * j[1, 1]) / det
        inv[1, 0] = (j[1, 2] * j[2, 0] - j[1, 0] * j[2, 2]) / det
        inv[1, 1] = (j[0, 0] * j[2, 2] - j[0, 2] * j[2, 0]) / det
        inv[1, 2] = (j[0, 2] * j[1, 0] - j[0, 0] * j[1, 2]) / det
        inv[2, 0] = (j[1, 0] * j[2, 1] - j[1, 1] * j[2, 0]) / det
        inv[2, 1] = (j[0, 1] * j[2, 0] - j[0, 0] * j[2, 1]) / det
        inv[2, 2] = (j[0, 0] * j[1, 1] - j[0, 1] * j[1, 0]) / det
    return det


@njit(parallel=True, cache=True)
def hex_geometry(x, conn, out_bgrad, out_vol, out_gamma, out_frame, out_half,
                 out_dn, out_wj, out_mindet, out_lumped):
    """Reference geometry of every hex8 (computed once).

    Parameters
    ----------
    x : (n_nodes, 3) float64, m
    conn : (n_hex, 8) int64
    out_bgrad : (n_hex, 8, 3) float64, 1/m
        Uniform gradient b_a = (1/V) int dN_a/dx dV (2x2x2 Gauss, exact for the trilinear map).
    out_vol : (n_hex,) float64, m^3
    out_gamma : (n_hex, 4, 8) float64
        Hourglass vectors gamma_alpha = h_alpha - (h_alpha . x_i) b_i (orthogonal to linear fields).
    out_frame : (n_hex, 3, 3) float64
        Rows: local orthonormal axes from the centroid Jacobian (Gram-Schmidt).
    out_half : (n_hex, 3) float64, m
        Half-lengths |dx/dxi_j| at the centroid.
    out_dn : (n_hex, 8, 8, 3) float64, 1/m
        dN_a/dx at the eight Gauss points (for the 2x2x2 element).
    out_wj : (n_hex, 8) float64, m^3
        Gauss weight times det J.
    out_mindet : (n_hex,) float64
        Smallest det J over Gauss points and corners (<= 0 means an inverted element).
    out_lumped : (n_hex, 8) float64, m^3
        int N_a dV (row-sum lumped volume per node).
    """
    ne = conn.shape[0]
    for e in prange(ne):
        jac = np.empty((3, 3))
        inv = np.empty((3, 3))
        dref = np.empty((8, 3))
        ce = conn[e]
        vol = 0.0
        mind = np.inf
        for a in range(8):
            out_lumped[e, a] = 0.0
            for i in range(3):
                out_bgrad[e, a, i] = 0.0
        g = 0
        for gz in (-GP, GP):
            for gy in (-GP, GP):
                for gx in (-GP, GP):
                    det = _jac_at(x, ce, gx, gy, gz, jac, dref)
                    det = _inv_det3(jac, inv)
                    mind = min(mind, det)
                    out_wj[e, g] = det
                    vol += det
                    for a in range(8):
                        na = (1 + gx * XI[a, 0]) * (1 + gy * XI[a, 1]) * (1 + gz * XI[a, 2]) / 8.0
                        out_lumped[e, a] += na * det
                        for i in range(3):
                            # dN/dx_i = sum_j dN/dxi_j * dxi_j/dx_i = dref[a, j] inv[j, i]
                            val = dref[a, 0] * inv[0, i] + dref[a, 1] * inv[1, i] + dref[a, 2] * inv[2, i]
                            out_dn[e, g, a, i] = val
                            out_bgrad[e, a, i] += val * det
                    g += 1
        for a in range(8):
            det = _jac_at(x, ce, XI[a, 0], XI[a, 1], XI[a, 2], jac, dref)
            mind = min(mind, _inv_det3(jac, inv))
        out_mindet[e] = mind
        out_vol[e] = vol
        if vol <= 0.0:
            continue
        for a in range(8):
            for i in range(3):
                out_bgrad[e, a, i] /= vol
        # hourglass projection
        for al in range(4):
            hx0 = 0.0
            hx1 = 0.0
            hx2 = 0.0
            for a in range(8):
                n = ce[a]
                hx0 += HG[al, a] * x[n, 0]
                hx1 += HG[al, a] * x[n, 1]
                hx2 += HG[al, a] * x[n, 2]
            for a in range(8):
                out_gamma[e, al, a] = HG[al, a] - (
                    hx0 * out_bgrad[e, a, 0] + hx1 * out_bgrad[e, a, 1] + hx2 * out_bgrad[e, a, 2])
        # local frame at the centroid
        _jac_at(x, ce, 0.0, 0.0, 0.0, jac, dref)
        l0 = math.sqrt(jac[0, 0] ** 2 + jac[1, 0] ** 2 + jac[2, 0] ** 2)
        l1 = math.sqrt(jac[0, 1] ** 2 + jac[1, 1] ** 2 + jac[2, 1] ** 2)
        l2 = math.sqrt(jac[0, 2] ** 2 + jac[1, 2] ** 2 + jac[2, 2] ** 2)
        out_half[e, 0] = l0
        out_half[e, 1] = l1
        out_half[e, 2] = l2
        e1 = (jac[0, 0] / l0, jac[1, 0] / l0, jac[2, 0] / l0)
        d = jac[0, 1] * e1[0] + jac[1, 1] * e1[1] + jac[2, 1] * e1[2]
        t0 = jac[0, 1] - d * e1[0]
        t1 = jac[1, 1] - d * e1[1]
        t2 = jac[2, 1] - d * e1[2]
        lt = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
        e2 = (t0 / lt, t1 / lt, t2 / lt)
        e3 = (e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0])
        for i in range(3):
            out_frame[e, 0, i] = e1[i]
            out_frame[e, 1, i] = e2[i]
            out_frame[e, 2, i] = e3[i]


@njit(cache=True)
def _hg_q(gam, R, w):
    """Generalised hourglass displacements q_{l,alpha} = (1/8) gamma_alpha . (R u)_l -> w[O_Q:O_Q+12]."""
    for l in range(3):
        for al in range(4):
            acc = 0.0
            for a in range(8):
                ul = R[l, 0] * w[O_UE + 3 * a] + R[l, 1] * w[O_UE + 3 * a + 1] + R[l, 2] * w[O_UE + 3 * a + 2]
                acc += gam[al, a] * ul
            w[O_Q + 4 * l + al] = acc / 8.0


@njit(cache=True)
def _hg_stiff(half, vol, E, nu, G, scale, w):
    """w[O_G:O_G+12] = dU/dq for q = w[O_Q:O_Q+12] (linear: also maps dq to dg).

    U(q) = sum over the three assumed-strain groups (V/3)/2 [e^T D_ps e + G g^2]
    + (V/9)/2 E sum_l (q_{l,3}/h_l)^2, D_ps the plane-stress moduli of the normal pair.
    """
    a_, b_, c_ = half[0], half[1], half[2]
    for k in range(12):
        w[O_G + k] = 0.0
    qx0, qx1, qx2, qx3 = w[O_Q + 0], w[O_Q + 1], w[O_Q + 2], w[O_Q + 3]
    qy0, qy1, qy2, qy3 = w[O_Q + 4], w[O_Q + 5], w[O_Q + 6], w[O_Q + 7]
    qz0, qz1, qz2, qz3 = w[O_Q + 8], w[O_Q + 9], w[O_Q + 10], w[O_Q + 11]
    v3 = scale * vol / 3.0
    es = E / (1.0 - nu * nu)
    # group linear in zeta: e_xx = qx2/a, e_yy = qy1/b, g_xy = qx1/b + qy2/a
    ex = qx2 / a_
    ey = qy1 / b_
    gg = qx1 / b_ + qy2 / a_
    w[O_G + 2] += v3 * es * (ex + nu * ey) / a_
    w[O_G + 5] += v3 * es * (ey + nu * ex) / b_
    w[O_G + 1] += v3 * G * gg / b_
    w[O_G + 6] += v3 * G * gg / a_
    # group linear in eta: e_xx = qx0/a, e_zz = qz1/c, g_xz = qx1/c + qz0/a
    ex = qx0 / a_
    ez = qz1 / c_
    gg = qx1 / c_ + qz0 / a_
    w[O_G + 0] += v3 * es * (ex + nu * ez) / a_
    w[O_G + 9] += v3 * es * (ez + nu * ex) / c_
    w[O_G + 1] += v3 * G * gg / c_
    w[O_G + 8] += v3 * G * gg / a_
    # group linear in xi: e_yy = qy0/b, e_zz = qz2/c, g_yz = qy2/c + qz0/b
    ey = qy0 / b_
    ez = qz2 / c_
    gg = qy2 / c_ + qz0 / b_
    w[O_G + 4] += v3 * es * (ey + nu * ez) / b_
    w[O_G + 10] += v3 * es * (ez + nu * ey) / c_
    w[O_G + 6] += v3 * G * gg / c_
    w[O_G + 8] += v3 * G * gg / b_
    # trilinear mode xi*eta*zeta
    v9 = scale * vol / 9.0
    w[O_G + 3] += v9 * E * qx3 / (a_ * a_)
    w[O_G + 7] += v9 * E * qy3 / (b_ * b_)
    w[O_G + 11] += v9 * E * qz3 / (c_ * c_)


@njit(cache=True)
def _hg_force(gam, R, g, fe):
    """fe[a] += sum_{alpha,l} (1/8) gamma_{alpha,a} g_{l,alpha} R_l (g: 12 generalised forces)."""
    for a in range(8):
        for i in range(3):
            acc = 0.0
            for al in range(4):
                ga = gam[al, a] / 8.0
                for l in range(3):
                    acc += ga * g[4 * l + al] * R[l, i]
            fe[a, i] += acc


@njit(cache=True)
def _hourglass(gam, R, half, vol, E, nu, G, scale, w, fe):
    """Add the (total-form, elastic) hourglass resistance to fe (8, 3) from w[O_UE:]."""
    _hg_q(gam, R, w)
    _hg_stiff(half, vol, E, nu, G, scale, w)
    _hg_force(gam, R, w[O_G:O_G + 12], fe)


@njit(cache=True)
def _strain_from(bg, w, eps):
    """eps (6) = B u for gradients bg (8, 3) and displacements w[O_UE:O_UE+24]."""
    for k in range(6):
        eps[k] = 0.0
    for a in range(8):
        ux = w[O_UE + 3 * a]
        uy = w[O_UE + 3 * a + 1]
        uz = w[O_UE + 3 * a + 2]
        b0, b1, b2 = bg[a, 0], bg[a, 1], bg[a, 2]
        eps[0] += b0 * ux
        eps[1] += b1 * uy
        eps[2] += b2 * uz
        eps[3] += b1 * ux + b0 * uy
        eps[4] += b2 * uy + b1 * uz
        eps[5] += b0 * uz + b2 * ux


@njit(cache=True)
def _add_btsigma(bg, s, wt, fe):
    """fe[a] += wt * sigma . b_a."""
    for a in range(8):
        b0, b1, b2 = bg[a, 0], bg[a, 1], bg[a, 2]
        fe[a, 0] += wt * (s[0] * b0 + s[3] * b1 + s[5] * b2)
        fe[a, 1] += wt * (s[3] * b0 + s[1] * b1 + s[4] * b2)
        fe[a, 2] += wt * (s[5] * b0 + s[4] * b1 + s[2] * b2)


#: Cubic start for the largest root y of 4 y^3 - 3 y = q, q in [0, 1] (y = cos(acos(q)/3),
#: 0.866..1); a least-squares fit, error below 7e-5, which two Newton steps take to round-off.
_CUBIC_START = (0.8660925189373911, 0.16521471728226367, -0.04063050500491641,
                0.009374484524025145)


@njit(cache=True)
def _trial_inside(s, sphi, c2, sig_t):
    """True when the stress s (6) lies inside every Mohr-Coulomb yield plane by a clear margin.

    The same test and margin as the fast path of :func:`~geosim.fem._mat_kernels.mc_update`,
    without its four trigonometric calls. With the mean stress p, J2, J3 of the deviator and
    r = 2 sqrt(J2/3), the principal deviatoric stresses are r y_k with y_k the roots of the
    Chebyshev cubic 4 y^3 - 3 y = c3, c3 = (3 sqrt(3)/2) J3 / J2^(3/2). The root of largest
    magnitude, |y| = cos(acos(|c3|)/3) in [0.866, 1], has the sign of c3 and is simple: a cubic
    start and two Newton steps give it to round-off; the other two are
    -y/2 +- sqrt(3 (1 - y^2))/2. A double root there is ill-conditioned in y, which limits
    their accuracy to ~1e-8 r, far inside the margin 1e-6 (|p| + r + 2 c cos phi): a point
    this test passes is one the full return leaves at its trial stress too.
    """
    pm = (s[0] + s[1] + s[2]) / 3.0
    d0 = s[0] - pm
    d1 = s[1] - pm
    d2 = s[2] - pm
    j2 = 0.5 * (d0 * d0 + d1 * d1 + d2 * d2) + s[3] * s[3] + s[4] * s[4] + s[5] * s[5]
    if j2 > 0.0:
        j3 = (d0 * (d1 * d2 - s[4] * s[4]) - s[3] * (s[3] * d2 - s[4] * s[5])
              + s[5] * (s[3] * s[4] - d1 * s[5]))
        sj = math.sqrt(j2)
        c3 = 1.5 * math.sqrt(3.0) * j3 / (j2 * sj)
        q = min(1.0, abs(c3))
        y = _CUBIC_START[0] + q * (_CUBIC_START[1] + q * (_CUBIC_START[2] + q * _CUBIC_START[3]))
        y -= (4.0 * y * y * y - 3.0 * y - q) / (12.0 * y * y - 3.0)
        y -= (4.0 * y * y * y - 3.0 * y - q) / (12.0 * y * y - 3.0)
        dq = 3.0 * (1.0 - y * y)
        sq = math.sqrt(dq) if dq > 0.0 else 0.0
        r = 2.0 * sj / math.sqrt(3.0)
        if c3 >= 0.0:
            hi = r * y
            lo = -0.5 * r * (y + sq)
        else:
            hi = 0.5 * r * (y + sq)
            lo = -r * y
    elif j2 == 0.0:
        r = hi = lo = 0.0
    else:
        return False  # not finite
    margin = 1e-6 * (abs(pm) + r + c2) + 1e-300
    # the main plane of the largest and smallest principal stress dominates the other two
    # (1 + sin phi > 0, 1 - sin phi > 0), the largest the tension planes
    return ((1.0 + sphi) * hi - (1.0 - sphi) * lo + 2.0 * sphi * pm - c2 < -margin
            and pm + hi - sig_t < -margin)


@njit(cache=True)
def _point_update(kind, s, de, K, G, c, sphi, cphi, spsi, sig_t, w, o_save):
    """:func:`~geosim.fem._mat_kernels.stress_update` of one point, its elastic case first.

    A Mohr-Coulomb point whose trial stress passes :func:`_trial_inside` keeps the trial
    stress, which is what the full update returns for it; any other goes to the full update
    from its old stress (saved in ``w[o_save:o_save + 6]``). Returns the plastic volumetric
    strain increment.
    """
    if kind == MOHR_COULOMB:
        for k in range(6):
            w[o_save + k] = s[k]
        elastic_update(s, de, K, G)
        if _trial_inside(s, sphi, 2.0 * c * cphi, sig_t):
            return 0.0
        for k in range(6):
            s[k] = w[o_save + k]
    return stress_update(kind, s, de, K, G, c, sphi, cphi, spsi, sig_t, w)


@njit(parallel=True, cache=True)
def hex1_forces(u, conn, active, mat, kind, Km, Gm, Em, num, cm, sphi, cphi, spsi, sigt,
                bgrad, vol, gamma, frame, half, hg_scale, stress, strain, epv, hq, hg, work,
                out_fe):
    """Internal forces of one-point hex8 elements, f_e = V B^T sigma + f_hourglass.

    Strain increment de = B u - strain[e]; stress[e] updated by the element's material
    (elastic or Mohr-Coulomb). The hourglass forces are incremental, g += beta K_hg dq,
    with beta = |d sigma| / |D de| the element's tangent ratio of this step (1 when
    elastic, floored at HG_FLOOR): a yielding element does not keep an elastic stiffness
    in its linear-strain modes. Inactive elements write zeros and keep their state.

    Parameters
    ----------
    u : (n_nodes, 3) float64, m, nodal displacements
    stress, strain : (n_hex, 6) float64 (Pa; -), updated in place
    epv : (n_hex,) float64, accumulated plastic volumetric strain
    hq, hg : (n_hex, 12) float64, hourglass generalised displacements (m) and forces (N)
    work : (n_hex, WORK) float64 scratch
    out_fe : (n_hex, 8, 3) float64, N, element nodal forces (written)
    """
    ne = conn.shape[0]
    for e in prange(ne):
        fe = out_fe[e]
        for a in range(8):
            fe[a, 0] = 0.0
            fe[a, 1] = 0.0
            fe[a, 2] = 0.0
        if not active[e]:
            continue
        w = work[e]
        ce = conn[e]
        for a in range(8):
            n = ce[a]
            w[O_UE + 3 * a] = u[n, 0]
            w[O_UE + 3 * a + 1] = u[n, 1]
            w[O_UE + 3 * a + 2] = u[n, 2]
        m = mat[e]
        eps = w[O_Q:O_Q + 6]
        _strain_from(bgrad[e], w, eps)
        de = w[O_G:O_G + 6]
        se = strain[e]
        for k in range(6):
            de[k] = eps[k] - se[k]
            se[k] = eps[k]
        s = stress[e]
        beta = 1.0
        if kind[m] != 0:
            # trial increment D de and old stress, for the tangent ratio
            for k in range(6):
                w[O_S + k] = s[k]
                w[O_S + 6 + k] = 0.0
            _elastic_into(w[O_S + 6:O_S + 12], de, Km[m], Gm[m])
        epv[e] += _point_update(kind[m], s, de, Km[m], Gm[m], cm[m], sphi[m], cphi[m],
                                spsi[m], sigt[m], w, O_Q + 6)
        if kind[m] != 0:
            tr2 = 0.0
            ac2 = 0.0
            for k in range(6):
                wk = 2.0 if k >= 3 else 1.0
                tr2 += wk * w[O_S + 6 + k] ** 2
                ac2 += wk * (s[k] - w[O_S + k]) ** 2
            if tr2 > 0.0:
                beta = min(1.0, max(HG_FLOOR, math.sqrt(ac2 / tr2)))
        _add_btsigma(bgrad[e], s, vol[e], fe)
        if hg_scale > 0.0:
            _hg_q(gamma[e], frame[e], w)
            for k in range(12):
                qk = w[O_Q + k]
                w[O_Q + k] = qk - hq[e, k]
                hq[e, k] = qk
            _hg_stiff(half[e], vol[e], Em[m], num[m], Gm[m], hg_scale * beta, w)
            for k in range(12):
                hg[e, k] += w[O_G + k]
            _hg_force(gamma[e], frame[e], hg[e], fe)


@njit(parallel=True, cache=True, _nrt=False)
def hex8_forces(u, conn, active, mat, kind, Km, Gm, cm, sphi, cphi, spsi, sigt,
                dn, wj, bgrad, stress, strain, epv, work, out_fe):
    """Internal forces of fully integrated 2x2x2 hex8 with B-bar (mean dilatation).

    At Gauss point g the strain is eps_g = B_g u with its volumetric part replaced by the
    element mean b . u; f = sum_g wJ_g [B_g^T sigma_g + p_g (b - B_g,vol)], p_g = tr(sigma_g)/3.
    One pass per Gauss point: its strain, stress update (:func:`_point_update`) and both force
    terms, added to the nodal force in the order of the two-pass form (same rounding).
    Compiled without reference counting (it allocates nothing): the row views it takes per
    element and Gauss point would otherwise each cost an atomic increment and decrement.

    stress, strain : (n_hex, 8, 6); epv : (n_hex, 8).
    """
    ne = conn.shape[0]
    for e in prange(ne):
        fe = out_fe[e]
        for a in range(8):
            fe[a, 0] = 0.0
            fe[a, 1] = 0.0
            fe[a, 2] = 0.0
        if not active[e]:
            continue
        w = work[e]
        ce = conn[e]
        for a in range(8):
            n = ce[a]
            w[O_UE + 3 * a] = u[n, 0]
            w[O_UE + 3 * a + 1] = u[n, 1]
            w[O_UE + 3 * a + 2] = u[n, 2]
        m = mat[e]
        km, K, G, c, sp, cp, ss, st = kind[m], Km[m], Gm[m], cm[m], sphi[m], cphi[m], spsi[m], sigt[m]
        bg = bgrad[e]
        e0 = 0.0
        e1 = 0.0
        e2 = 0.0
        for a in range(8):
            e0 += bg[a, 0] * w[O_UE + 3 * a]
            e1 += bg[a, 1] * w[O_UE + 3 * a + 1]
            e2 += bg[a, 2] * w[O_UE + 3 * a + 2]
        vbar = (e0 + e1 + e2) / 3.0
        de = w[O_G:O_G + 6]
        for g in range(8):
            d = dn[e, g]
            # eps_g = B_g u (the sums of _strain_from, in its order)
            e0 = 0.0
            e1 = 0.0
            e2 = 0.0
            e3 = 0.0
            e4 = 0.0
            e5 = 0.0
            for a in range(8):
                ux = w[O_UE + 3 * a]
                uy = w[O_UE + 3 * a + 1]
                uz = w[O_UE + 3 * a + 2]
                b0 = d[a, 0]
                b1 = d[a, 1]
                b2 = d[a, 2]
                e0 += b0 * ux
                e1 += b1 * uy
                e2 += b2 * uz
                e3 += b1 * ux + b0 * uy
                e4 += b2 * uy + b1 * uz
                e5 += b0 * uz + b2 * ux
            vg = (e0 + e1 + e2) / 3.0
            e0 += vbar - vg
            e1 += vbar - vg
            e2 += vbar - vg
            se = strain[e, g]
            de[0] = e0 - se[0]
            de[1] = e1 - se[1]
            de[2] = e2 - se[2]
            de[3] = e3 - se[3]
            de[4] = e4 - se[4]
            de[5] = e5 - se[5]
            se[0] = e0
            se[1] = e1
            se[2] = e2
            se[3] = e3
            se[4] = e4
            se[5] = e5
            s = stress[e, g]
            epv[e, g] += _point_update(km, s, de, K, G, c, sp, cp, ss, st, w, O_S)
            wt = wj[e, g]
            s0 = s[0]
            s1 = s[1]
            s2 = s[2]
            s3 = s[3]
            s4 = s[4]
            s5 = s[5]
            wp = wt * ((s0 + s1 + s2) / 3.0)
            for a in range(8):
                b0 = d[a, 0]
                b1 = d[a, 1]
                b2 = d[a, 2]
                fe[a, 0] = (fe[a, 0] + wt * (s0 * b0 + s3 * b1 + s5 * b2)) + wp * (bg[a, 0] - b0)
                fe[a, 1] = (fe[a, 1] + wt * (s3 * b0 + s1 * b1 + s4 * b2)) + wp * (bg[a, 1] - b1)
                fe[a, 2] = (fe[a, 2] + wt * (s5 * b0 + s4 * b1 + s2 * b2)) + wp * (bg[a, 2] - b2)


@njit(parallel=True, cache=True)
def hex_stiffness_rows(conn, mat, Km, Gm, Em, num, full, bgrad, vol, gamma, frame, half,
                       hg_scale, dn, wj, out_rows, out_diag):
    """Elastic element stiffness row sums sum_j |K_ij| and diagonal K_ii, per element DOF.

    Column j of K_e is the linear elastic force of a unit displacement of DOF j (zero
    initial stress). These feed the Gerschgorin bound (paper eq. 20) and the fictitious
    mass. out_rows, out_diag : (n_hex, 8, 3) float64, N/m.
    """
    ne = conn.shape[0]
    for e in prange(ne):
        w = np.zeros(WORK)
        fe = np.zeros((8, 3))
        s = np.zeros(6)
        eps = np.zeros(6)
        m = mat[e]
        for a in range(8):
            for i in range(3):
                out_rows[e, a, i] = 0.0
        for j in range(24):
            for k in range(24):
                w[O_UE + k] = 0.0
            w[O_UE + j] = 1.0
            for a in range(8):
                for i in range(3):
                    fe[a, i] = 0.0
            if full:
                _strain_from(bgrad[e], w, eps)
                vbar = (eps[0] + eps[1] + eps[2]) / 3.0
                for g in range(8):
                    _strain_from(dn[e, g], w, eps)
                    vg = (eps[0] + eps[1] + eps[2]) / 3.0
                    for k in range(3):
                        eps[k] += vbar - vg
                    for k in range(6):
                        s[k] = 0.0
                    _elastic_into(s, eps, Km[m], Gm[m])
                    _add_btsigma(dn[e, g], s, wj[e, g], fe)
                    p = (s[0] + s[1] + s[2]) / 3.0
                    for a in range(8):
                        for i in range(3):
                            fe[a, i] += wj[e, g] * p * (bgrad[e, a, i] - dn[e, g, a, i])
            else:
                _strain_from(bgrad[e], w, eps)
                for k in range(6):
                    s[k] = 0.0
                _elastic_into(s, eps, Km[m], Gm[m])
                _add_btsigma(bgrad[e], s, vol[e], fe)
                if hg_scale > 0.0:
                    _hourglass(gamma[e], frame[e], half[e], vol[e], Em[m], num[m], Gm[m],
                               hg_scale, w, fe)
            for a in range(8):
                for i in range(3):
                    out_rows[e, a, i] += abs(fe[a, i])
            out_diag[e, j // 3, j % 3] = fe[j // 3, j % 3]


@njit(cache=True)
def _add_bt_d_b(ga, gb, K, G, wt, kmat, r0, c0):
    """kmat[r0 + 3a + i, c0 + 3b + j] += wt (B_a^T D B_b)_ij for gradient rows ga (na, 3), gb (nb, 3).

    B_a is the (6, 3) strain-displacement block of gradient g_a (Voigt xx yy zz xy yz zx,
    engineering shears), D isotropic with lam = K - 2G/3:
    (B_a^T D B_b)_ij = lam g_ai g_bj + G (g_aj g_bi + delta_ij g_a . g_b).
    """
    lam = K - 2.0 * G / 3.0
    for a in range(ga.shape[0]):
        for b in range(gb.shape[0]):
            dot = ga[a, 0] * gb[b, 0] + ga[a, 1] * gb[b, 1] + ga[a, 2] * gb[b, 2]
            for i in range(3):
                for j in range(3):
                    v = lam * ga[a, i] * gb[b, j] + G * ga[a, j] * gb[b, i]
                    if i == j:
                        v += G * dot
                    kmat[r0 + 3 * a + i, c0 + 3 * b + j] += wt * v


@njit(cache=True)
def _cholesky_solve(a, rhs):
    """Overwrite rhs (n, m) with a^-1 rhs for symmetric positive definite a (n, n); a is destroyed."""
    n = a.shape[0]
    for j in range(n):
        d = a[j, j]
        for k in range(j):
            d -= a[j, k] * a[j, k]
        if d <= 0.0:
            return False
        d = math.sqrt(d)
        a[j, j] = d
        for i in range(j + 1, n):
            v = a[i, j]
            for k in range(j):
                v -= a[i, k] * a[j, k]
            a[i, j] = v / d
    for c in range(rhs.shape[1]):
        for i in range(n):
            v = rhs[i, c]
            for k in range(i):
                v -= a[i, k] * rhs[k, c]
            rhs[i, c] = v / a[i, i]
        for i in range(n - 1, -1, -1):
            v = rhs[i, c]
            for k in range(i + 1, n):
                v -= a[k, i] * rhs[k, c]
            rhs[i, c] = v / a[i, i]
    return True


@njit(parallel=True, cache=True)
def hexim_stiffness(x, conn, mat, Km, Gm, dn, wj, out_ke, out_ok):
    """Condensed stiffness of incompatible-modes hex8 elements (computed once, at build time).

    u = sum_a N_a u_a + sum_k P_k alpha_k, P = (1 - xi^2, 1 - eta^2, 1 - zeta^2), one
    alpha_k (3,) per mode (Wilson, Taylor, Doherty &
    Ghaboussi 1973). The modes' gradients use
    the centroid Jacobian J0 and the factor det J0 / det J (Taylor, Beresford & Wilson 1976):
    dP_k/dx = (det J0 / det J) J0^-T dP_k/dxi, so int dP_k/dx dV = 0 and a linear field,
    which makes alpha = 0, passes the patch test on any mesh. With 2x2x2 Gauss,
    K_uu = sum_g wJ_g B_g^T D B_g, K_ua = sum_g wJ_g B_g^T D G_g, K_aa = sum_g wJ_g G_g^T D G_g,
    and the modes are condensed statically: K_e = K_uu - K_ua K_aa^-1 K_au.

    Parameters
    ----------
    x : (n_nodes, 3) float64, m
    conn : (n_hex, 8) int64
    mat : (n_hex,) int64; Km, Gm : (n_mat,) float64, Pa (bulk and shear moduli)
    dn : (n_hex, 8, 8, 3) float64, 1/m, dN_a/dx at the Gauss points (:func:`hex_geometry`)
    wj : (n_hex, 8) float64, m^3, Gauss weight times det J
    out_ke : (n_hex, 24, 24) float64, N/m, written; DOF 3 a + i is component i of node a
    out_ok : (n_hex,) bool, False where K_aa was not positive definite
    """
    ne = conn.shape[0]
    for e in prange(ne):
        jac = np.empty((3, 3))
        inv0 = np.empty((3, 3))
        dref = np.empty((8, 3))
        gm = np.empty((3, 3))  # dP_k/dx_i at one Gauss point, row k
        kua = np.zeros((24, 9))
        kaa = np.zeros((9, 9))
        kau = np.empty((9, 24))
        ke = out_ke[e]
        m = mat[e]
        K, G = Km[m], Gm[m]
        for r in range(24):
            for c in range(24):
                ke[r, c] = 0.0
        _jac_at(x, conn[e], 0.0, 0.0, 0.0, jac, dref)
        det0 = _inv_det3(jac, inv0)
        g = 0
        for gz in (-GP, GP):
            for gy in (-GP, GP):
                for gx in (-GP, GP):
                    det = wj[e, g]  # the Gauss weight is 1
                    xg = (gx, gy, gz)
                    for k in range(3):
                        for i in range(3):
                            # dP_k/dxi_j = -2 xi_k delta_jk
                            gm[k, i] = (det0 / det) * (-2.0 * xg[k]) * inv0[k, i]
                    _add_bt_d_b(dn[e, g], dn[e, g], K, G, det, ke, 0, 0)
                    _add_bt_d_b(dn[e, g], gm, K, G, det, kua, 0, 0)
                    _add_bt_d_b(gm, gm, K, G, det, kaa, 0, 0)
                    g += 1
        for r in range(9):
            for c in range(24):
                kau[r, c] = kua[c, r]
        out_ok[e] = _cholesky_solve(kaa, kau)  # kau <- K_aa^-1 K_au
        for r in range(24):
            for c in range(24):
                acc = 0.0
                for k in range(9):
                    acc += kua[r, k] * kau[k, c]
                ke[r, c] -= acc
        for r in range(24):  # exact symmetry against round-off
            for c in range(r + 1, 24):
                v = 0.5 * (ke[r, c] + ke[c, r])
                ke[r, c] = v
                ke[c, r] = v


@njit(parallel=True, cache=True)
def hexim_forces(u, conn, active, mat, Km, Gm, ke, bgrad, vol, stress, strain, work, out_fe):
    """Internal forces of incompatible-modes hex8 elements, f_e = K_e u_e + V B^T sigma_0.

    K_e (:func:`hexim_stiffness`) is the condensed linear elastic stiffness. The element-mean
    strain is B u_e with the uniform gradient B (``bgrad``): the modes' gradients integrate
    to zero over the element, so they add nothing to the mean. The stress, the element mean,
    is advanced by D (B u_e - strain[e]); sigma_0 = stress - D B u_e is the part not produced
    by the displacement (an initial, e.g. geostatic, stress), which is constant over the
    element and so loads the nodes by V B^T sigma_0 and the condensed modes not at all.
    Inactive elements write zeros and keep their state.

    Parameters
    ----------
    u : (n_nodes, 3) float64, m
    ke : (n_hex, 24, 24) float64, N/m
    bgrad : (n_hex, 8, 3) float64, 1/m; vol : (n_hex,) float64, m^3
    stress, strain : (n_hex, 6) float64 (Pa; -), element means, updated in place
    work : (n_hex, WORK) float64 scratch
    out_fe : (n_hex, 8, 3) float64, N, element nodal forces (written)
    """
    ne = conn.shape[0]
    for e in prange(ne):
        fe = out_fe[e]
        for a in range(8):
            fe[a, 0] = 0.0
            fe[a, 1] = 0.0
            fe[a, 2] = 0.0
        if not active[e]:
            continue
        w = work[e]
        ce = conn[e]
        for a in range(8):
            n = ce[a]
            w[O_UE + 3 * a] = u[n, 0]
            w[O_UE + 3 * a + 1] = u[n, 1]
            w[O_UE + 3 * a + 2] = u[n, 2]
        k_e = ke[e]
        for r in range(24):
            acc = 0.0
            for c in range(24):
                acc += k_e[r, c] * w[O_UE + c]
            fe[r // 3, r % 3] = acc
        m = mat[e]
        eps = w[O_Q:O_Q + 6]
        _strain_from(bgrad[e], w, eps)
        de = w[O_G:O_G + 6]
        se = strain[e]
        for k in range(6):
            de[k] = eps[k] - se[k]
            se[k] = eps[k]
        s = stress[e]
        _elastic_into(s, de, Km[m], Gm[m])
        s0 = w[O_S:O_S + 6]
        for k in range(6):
            s0[k] = -s[k]
        _elastic_into(s0, eps, Km[m], Gm[m])  # -sigma_0 = D eps - stress
        for k in range(6):
            s0[k] = -s0[k]
        _add_btsigma(bgrad[e], s0, vol[e], fe)


@njit(cache=True)
def _elastic_into(s, eps, K, G):
    lam = K - 2.0 * G / 3.0
    tr = eps[0] + eps[1] + eps[2]
    for k in range(3):
        s[k] += lam * tr + 2.0 * G * eps[k]
    for k in range(3, 6):
        s[k] += G * eps[k]
