"""The DE contact law as small scalar Numba functions (paper eqs. 4–13).

These functions take scalars and one row of a history array, so the sphere–sphere loop,
the rigid walls and the sphere–facet interface (``geosim.interface``) all evaluate the same
law. A contact joins body *i* to body *j*; ``n`` is the unit normal from *i* towards *j*.

Sign conventions
----------------
* ``fn >= 0`` is the magnitude of the repulsive normal force; the force on *i* is
  ``-fn·n + fs`` and the force on *j* is ``fn·n - fs``.
* ``fs`` (stored in ``hist_s[p]``) is the shear force acting on *i*.
* ``mr`` (stored in ``hist_r[p]``) is the rolling moment acting on *i*; *j* gets ``-mr``.
* The torques (eq. 13) are ``a_i·n × fs + mr`` on *i* and ``a_j·n × fs − mr`` on *j*, with
  the lever arms ``a_i = r_i − δ/2``, ``a_j = r_j − δ/2`` to the contact point in the middle
  of the overlap, which conserves angular momentum exactly.

The increments of a step
------------------------
Over a step the centres move by ``Δx = v·dt`` (the leapfrog's mid-step velocities), and
the contact point's relative displacement is ``∫ B(x) dx``, with ``B`` the map from body
motions to the tangential velocity at the contact; ``B`` depends on the normal and the
lever arms. In damped runs the whole increment is taken with the current geometry
(``DESolver(trapezoidal=False)``, the default when any material has Cundall damping). With
``trapezoidal`` (``DESolver``'s default for undamped runs, or ``trapezoidal=True``) the
sphere loop and the walls take it by
the trapezoidal rule: half with the geometry of the step before (``x − v·dt``), added
before the history is carried into the new contact plane, and half with the current
geometry, added after; likewise the rolling increment (the loops linearise the geometry
of the step before in ``v·dt/d``). The leapfrog's work over a step is trapezoidal too,
``½(F_{n−1} + F_n)·Δx``; with both halves carried by the same rotation, the spring's
energy change then differs from that work by terms quadratic in the increment only. With
the default the difference has a part proportional to the spring force, ``½ f·(B_n −
B_{n−1})·Δx`` (``B`` of either step taken in the current frame), which accumulates: the
energy of an undamped lattice drifts (docs/validation_dem.md, Known limits). With
``trapezoidal`` the twist of the carried history about the normal (``fs + θ n × fs``,
``θ = ½dt(ω_i + ω_j)·n``) is also taken as a rotation, scaled by ``(1 + θ²)^−½``: the
first-order form lengthens ``fs`` by ``(1 + θ²)^½`` every step, a small energy gain that
never changes sign and that the trapezoidal increments would otherwise leave as the one
steady part of their drift. The interface (``geosim.interface``) calls
:func:`linear_contact`, the default form.
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, inline="always")
def series(k_a: float, k_b: float) -> float:
    """Series combination ``k_a·k_b/(k_a + k_b)`` of two springs (eq. 6)."""
    return k_a * k_b / (k_a + k_b)


@njit(cache=True, inline="always")
def pair_parameters(r_i, mat_i, r_j, mat_j, young, stiffness_ratio, tan_friction,
                    rolling_stiffness, rolling_plastic):
    """Contact constants of a pair from per-material arrays.

    ``K_n = k_i k_j/(k_i + k_j)`` with ``k = 2·E·r`` (eq. 6a), ``K_s`` likewise with
    ``α·k`` (eq. 6b), ``tan φ = tan min(φ_i, φ_j)`` (eq. 7), rolling stiffness
    ``k_r = β K_s r²`` (eq. 9) and plastic coefficient ``η r`` (eq. 10) with
    ``r = (r_i + r_j)/2`` (eq. 6c). For a wall pass ``r_j = r_i``.

    Returns
    -------
    (k_n N/m, k_s N/m, tan_phi, k_r N·m/rad, eta_r m)
    """
    kn_i = 2.0 * young[mat_i] * r_i
    kn_j = 2.0 * young[mat_j] * r_j
    k_n = series(kn_i, kn_j)
    k_s = series(stiffness_ratio[mat_i] * kn_i, stiffness_ratio[mat_j] * kn_j)
    tan_phi = min(tan_friction[mat_i], tan_friction[mat_j])
    r = 0.5 * (r_i + r_j)
    k_r = min(rolling_stiffness[mat_i], rolling_stiffness[mat_j]) * k_s * r * r
    eta_r = min(rolling_plastic[mat_i], rolling_plastic[mat_j]) * r
    return k_n, k_s, tan_phi, k_r, eta_r


@njit(cache=True, inline="always")
def _rotate_into_plane(hx, hy, hz, nx, ny, nz):
    """Project ``(hx, hy, hz)`` onto the plane normal to n, keeping its length."""
    old2 = hx * hx + hy * hy + hz * hz
    if old2 == 0.0:
        return 0.0, 0.0, 0.0
    hn = hx * nx + hy * ny + hz * nz
    hx -= hn * nx
    hy -= hn * ny
    hz -= hn * nz
    new2 = hx * hx + hy * hy + hz * hz
    if new2 > 0.0:
        s = math.sqrt(old2 / new2)
        return hx * s, hy * s, hz * s
    return 0.0, 0.0, 0.0


@njit(cache=True, inline="always")
def _tangential_velocity(nx, ny, nz, a_i, a_j, dvx, dvy, dvz, wix, wiy, wiz, wjx, wjy, wjz):
    """In-plane part of ``dv − (a_i ω_i + a_j ω_j) × n``, the velocity of *j* relative to
    *i* at the contact point."""
    sx = a_i * wix + a_j * wjx
    sy = a_i * wiy + a_j * wjy
    sz = a_i * wiz + a_j * wjz
    vx = dvx - (sy * nz - sz * ny)
    vy = dvy - (sz * nx - sx * nz)
    vz = dvz - (sx * ny - sy * nx)
    vn = vx * nx + vy * ny + vz * nz
    return vx - vn * nx, vy - vn * ny, vz - vn * nz


@njit(cache=True, inline="always")
def shear_half_increment(ox, oy, oz, b_i, b_j, dvx, dvy, dvz, wix, wiy, wiz, wjx, wjy, wjz,
                         k_s, dt, hsx, hsy, hsz):
    """First half of the trapezoidal shear increment: ``hs + ½K_s·v_t·dt`` with ``v_t``
    taken at the geometry of the step before (positions ``x − v·dt``: unit normal ``o``,
    lever arms ``b_i, b_j``) and the step's velocities. The sum is the history to hand to
    :func:`linear_contact_values` with ``share = 0.5``.

    Returns
    -------
    hsx, hsy, hsz : float, N
    """
    ux, uy, uz = _tangential_velocity(ox, oy, oz, b_i, b_j, dvx, dvy, dvz,
                                      wix, wiy, wiz, wjx, wjy, wjz)
    h = 0.5 * k_s * dt
    return hsx + h * ux, hsy + h * uy, hsz + h * uz


@njit(cache=True, inline="always")
def rolling_half_increment(ox, oy, oz, wix, wiy, wiz, wjx, wjy, wjz, k_r, dt, hrx, hry, hrz):
    """First half of the trapezoidal rolling increment: ``mr − ½k_r·ω_r·dt`` with ``ω_r``
    the part of ``ω_i − ω_j`` in the contact plane of the step before (unit normal ``o``).

    Returns
    -------
    hrx, hry, hrz : float, N·m
    """
    rx = wix - wjx
    ry = wiy - wjy
    rz = wiz - wjz
    rn = rx * ox + ry * oy + rz * oz
    g = 0.5 * k_r * dt
    return hrx - g * (rx - rn * ox), hry - g * (ry - rn * oy), hrz - g * (rz - rn * oz)


@njit(cache=True, inline="always")
def linear_contact_values(nx, ny, nz, delta, a_i, a_j,
                          dvx, dvy, dvz, wix, wiy, wiz, wjx, wjy, wjz,
                          k_n, k_s, tan_phi, k_r, eta_r, dt,
                          hsx, hsy, hsz, hrx, hry, hrz, with_rolling, share):
    """:func:`linear_contact` on history values instead of history rows.

    ``hs*`` is the shear force and ``hr*`` the rolling moment on *i* of the step before;
    the returned ``fs`` is the new shear history, and ``mr`` the new rolling history when
    ``with_rolling and k_r > 0`` (otherwise the rolling history is left as it was and
    ``mr`` is zero). The loops over contacts call this form: an array handed to an inlined
    helper costs Numba a reference-count increment and decrement per call, atomic
    operations on a counter that every thread shares (measured: 18 % of the one-thread
    force loop at 50k spheres, more on two threads).

    ``share`` is the part of the shear increment ``K_s·v_t·dt`` (and of the rolling one,
    ``−k_r·ω_r·dt``) taken with the current geometry, after the history is carried into
    the current plane: 1 for the whole increment, 0.5 when the loop has added the other
    half with the geometry of the step before (:func:`shear_half_increment`,
    :func:`rolling_half_increment`; the trapezoidal rule of the module notes); with
    ``share < 1`` the twist keeps the shear history's length. Not more
    than 30 arguments: CPython passes a call with more as ``*args``, which Numba cannot
    inline.

    Returns
    -------
    fn, fsx, fsy, fsz, mrx, mry, mrz : float
    """
    h = share * k_s * dt
    # velocity of j relative to i at the contact point: dv - (a_i w_i + a_j w_j) x n
    vx, vy, vz = _tangential_velocity(nx, ny, nz, a_i, a_j, dvx, dvy, dvz,
                                      wix, wiy, wiz, wjx, wjy, wjz)
    # shear force carried into the current contact plane, then twisted with the mean spin
    fsx, fsy, fsz = _rotate_into_plane(hsx, hsy, hsz, nx, ny, nz)
    th = 0.5 * dt * ((wix + wjx) * nx + (wiy + wjy) * ny + (wiz + wjz) * nz)
    tx = ny * fsz - nz * fsy
    ty = nz * fsx - nx * fsz
    tz = nx * fsy - ny * fsx
    if share < 1.0:
        # the twist as a rotation, which keeps the carried history's length (module notes)
        q = 1.0 / math.sqrt(1.0 + th * th)
        fsx = (fsx + th * tx) * q
        fsy = (fsy + th * ty) * q
        fsz = (fsz + th * tz) * q
        tx = 0.0
        ty = 0.0
        tz = 0.0
    fsx += th * tx + h * vx
    fsy += th * ty + h * vy
    fsz += th * tz + h * vz
    fn = k_n * delta
    cap = tan_phi * fn
    f2 = fsx * fsx + fsy * fsy + fsz * fsz
    if f2 > cap * cap:
        s = cap / math.sqrt(f2)
        fsx *= s
        fsy *= s
        fsz *= s
    mrx = 0.0
    mry = 0.0
    mrz = 0.0
    if with_rolling and k_r > 0.0:
        mrx, mry, mrz = _rotate_into_plane(hrx, hry, hrz, nx, ny, nz)
        rx = wix - wjx
        ry = wiy - wjy
        rz = wiz - wjz
        rn = rx * nx + ry * ny + rz * nz
        g = share * k_r * dt
        mrx -= g * (rx - rn * nx)
        mry -= g * (ry - rn * ny)
        mrz -= g * (rz - rn * nz)
        mcap = eta_r * fn
        m2 = mrx * mrx + mry * mry + mrz * mrz
        if m2 > mcap * mcap:
            s = mcap / math.sqrt(m2)
            mrx *= s
            mry *= s
            mrz *= s
    return fn, fsx, fsy, fsz, mrx, mry, mrz


@njit(cache=True, inline="always")
def linear_contact(nx, ny, nz, delta, a_i, a_j,
                   dvx, dvy, dvz, wix, wiy, wiz, wjx, wjy, wjz,
                   k_n, k_s, tan_phi, k_r, eta_r, dt, hist_s, hist_r, p, with_rolling):
    """Linear spring–slider contact with rolling resistance; updates the history row ``p``.

    Parameters
    ----------
    nx, ny, nz : float
        Unit normal from *i* to *j*.
    delta : float, m
        Overlap ``r_i + r_j − d > 0``.
    a_i, a_j : float, m
        Lever arms from the centres to the contact point.
    dvx, dvy, dvz : float, m/s
        ``v_j − v_i`` (centre velocities; a wall passes its own velocity as ``v_j``).
    wi*, wj* : float, rad/s
        Angular velocities (a wall passes zeros).
    k_n, k_s, tan_phi, k_r, eta_r : float
        From :func:`pair_parameters`.
    dt : float, s
    hist_s : float64 (n_pairs, 3), N
        Shear force on *i*, rotated into the current plane then incremented:
        ``fs ← R·fs + K_s·v_t·dt`` (eq. 4b), capped at ``|fs| ≤ fn·tan φ`` (eq. 7).
    hist_r : float64 (n_pairs, 3), N·m
        Rolling moment on *i*: ``mr ← R·mr − k_r·ω_r·dt`` (eqs. 8–9), capped at
        ``|mr| ≤ η·r·fn`` (eqs. 10–12). Only touched when ``with_rolling``.
    p : int
        History row.
    with_rolling : bool

    Returns
    -------
    fn, fsx, fsy, fsz, mrx, mry, mrz : float
        Normal force magnitude ``K_n·δ`` (eq. 4a), shear force and rolling moment on *i*.
    """
    hrx = hist_r[p, 0] if with_rolling else 0.0
    hry = hist_r[p, 1] if with_rolling else 0.0
    hrz = hist_r[p, 2] if with_rolling else 0.0
    fn, fsx, fsy, fsz, mrx, mry, mrz = linear_contact_values(
        nx, ny, nz, delta, a_i, a_j, dvx, dvy, dvz, wix, wiy, wiz, wjx, wjy, wjz,
        k_n, k_s, tan_phi, k_r, eta_r, dt, hist_s[p, 0], hist_s[p, 1], hist_s[p, 2],
        hrx, hry, hrz, with_rolling, 1.0)
    hist_s[p, 0] = fsx
    hist_s[p, 1] = fsy
    hist_s[p, 2] = fsz
    if with_rolling and k_r > 0.0:
        hist_r[p, 0] = mrx
        hist_r[p, 1] = mry
        hist_r[p, 2] = mrz
    return fn, fsx, fsy, fsz, mrx, mry, mrz
