"""DE verification against closed forms (Dang & Meguid 2011, eqs. 4–13, 21, 27–28)."""

from __future__ import annotations

import numpy as np
import pytest

import geosim.dem as dem

E = 1e7  # Pa
R = 0.1  # m
RHO = 2000.0


def _mass(r=R, rho=RHO):
    return rho * 4.0 / 3.0 * np.pi * r**3


def test_two_sphere_collision_duration_and_no_energy_loss():
    """Head-on collision: contact lasts π√(m*/K_n) and the speed comes back undamped."""
    mats = dem.make_materials(E, 0.5, 30.0, RHO)
    v0 = 0.5
    st = dem.make_state([[0, 0, 0], [2 * R + 1e-4, 0, 0]], R, mats,
                        vel=[[v0, 0, 0], [-v0, 0, 0]])
    m = _mass()
    k_n = E * R  # 2ER·2ER/(2ER + 2ER)
    t_c = np.pi * np.sqrt(0.5 * m / k_n)
    dt = t_c / 2000
    sol = dem.DESolver(st, mats, dt=dt, gravity=(0, 0, 0))
    ke0 = dem.kinetic_energy(st)
    n_contact = 0
    for _ in range(6000):
        sol.step(1)
        d = np.linalg.norm(st.pos[1] - st.pos[0])
        n_contact += d < 2 * R
    assert n_contact * dt == pytest.approx(t_c, rel=2e-3)
    assert dem.kinetic_energy(st) == pytest.approx(ke0, rel=1e-3)
    assert st.vel[0, 0] == pytest.approx(-v0, rel=1e-3)


@pytest.mark.parametrize("e_wall", [E, 1e4 * E])
def test_sphere_resting_on_wall_static_overlap(e_wall):
    """Static overlap m·g/K_n, K_n = 2E_s r·2E_w r/(2E_s r + 2E_w r) (series, eq. 6a)."""
    mats = dem.make_materials([E, e_wall], 0.5, 30.0, RHO, damping=0.3)
    st = dem.make_state([[0, 0, R]], R, mats, material=0)
    walls = dem.Walls([[0, 0, 0]], [[0, 0, 1]], np.zeros(3), 1)
    sol = dem.DESolver(st, mats, walls)
    sol.step(20000)
    k_n = (2 * E * R) * (2 * e_wall * R) / (2 * E * R + 2 * e_wall * R)
    overlap = R - st.pos[0, 2]
    assert overlap == pytest.approx(_mass() * 9.81 / k_n, rel=1e-6)
    assert walls.out_force[0, 2] == pytest.approx(-_mass() * 9.81, rel=1e-6)


def test_cundall_damping_amplitude_ratio():
    """Free oscillation on a wall: each half cycle shrinks the amplitude by √((1−λ)/(1+λ))."""
    lam = 0.1
    mats = dem.make_materials(E, 0.5, 30.0, RHO, damping=lam)
    m = _mass()
    k_n = E * R
    z_eq = R - m * 9.81 / k_n
    a0 = 0.5 * m * 9.81 / k_n  # stays in contact
    st = dem.make_state([[0, 0, z_eq - a0]], R, mats)
    walls = dem.Walls([[0, 0, 0]], [[0, 0, 1]], np.zeros(3), 0)
    period = 2 * np.pi * np.sqrt(m / k_n)
    sol = dem.DESolver(st, mats, walls, dt=period / 4000)
    z = []
    for _ in range(4 * 4000):
        sol.step(1)
        z.append(st.pos[0, 2] - z_eq)
    z = np.array(z)
    ext = [abs(z[k]) for k in range(1, len(z) - 1)
           if abs(z[k]) >= abs(z[k - 1]) and abs(z[k]) >= abs(z[k + 1]) and abs(z[k]) > 1e-12]
    ratios = np.array(ext[1:6]) / np.array(ext[0:5])
    assert ratios == pytest.approx(np.sqrt((1 - lam) / (1 + lam)), rel=5e-3)


def _gravity(theta_deg):
    th = np.deg2rad(theta_deg)
    return 9.81 * np.array([np.sin(th), 0.0, -np.cos(th)])


@pytest.mark.parametrize("dtheta", [-0.5, 0.5, 3.0])
def test_block_on_incline_slides_only_above_friction(dtheta):
    """Slides iff tan θ > μ (eq. 7), then with a = g(sin θ − μ cos θ).

    Four touching spheres on a wall (friction 20°, spheres 40°, strong rolling resistance so
    they cannot roll); gravity is tilted slowly with damping (no dynamic overshoot of the
    shear springs), then damping is switched off and the block is watched.
    """
    phi_wall = 20.0
    theta = phi_wall + dtheta

    def materials(damping):
        return dem.make_materials(E, 0.5, [40.0, phi_wall], RHO, damping=damping,
                                  rolling_stiffness=1.0, rolling_plastic=2.0)

    xy = [[0, 0], [2 * R, 0], [0, 2 * R], [2 * R, 2 * R]]
    st = dem.make_state([[x, y, R] for x, y in xy], R, materials(0.0), material=0)
    walls = dem.Walls([[0, 0, 0]], [[0, 0, 1]], np.zeros(3), 1)
    sol = dem.DESolver(st, materials(0.5), walls, gravity=_gravity(0.0))
    sol.step(3000)
    ramp_to = min(theta, phi_wall - 0.5)
    for k in range(1, 101):
        sol.gravity = _gravity(ramp_to * k / 100)
        sol.step(200)
    sol.gravity = _gravity(theta)
    sol.materials = materials(0.0)
    x0 = st.pos[:, 0].copy()
    n = 20000
    sol.step(n)
    t = n * sol.dt
    dx = np.mean(st.pos[:, 0] - x0)
    th = np.deg2rad(theta)
    mu = np.tan(np.deg2rad(phi_wall))
    if np.tan(th) <= mu:
        # only the elastic shear spring takes the small change of load
        k_s = 0.5 * E * R
        assert abs(dx) < _mass() * 9.81 / k_s
    else:
        a = 9.81 * (np.sin(th) - mu * np.cos(th))
        assert dx == pytest.approx(0.5 * a * t * t, rel=0.03)


@pytest.mark.parametrize("fraction", [0.9, 1.1])
def test_torque_rolls_only_above_plastic_moment(fraction):
    """Applied torque T: static with rotation T/k_r below η·r·|F_n| (eqs. 8–12), rolls above."""
    beta, eta = 0.5, 0.3
    mats = dem.make_materials(E, 0.5, 60.0, RHO, damping=0.3, rolling_stiffness=beta,
                              rolling_plastic=eta)
    st = dem.make_state([[0, 0, R]], R, mats)
    walls = dem.Walls([[0, 0, 0]], [[0, 0, 1]], np.zeros(3), 0)
    sol = dem.DESolver(st, mats, walls)
    sol.step(5000)
    m = _mass()
    torque = fraction * eta * R * m * 9.81
    k_s = 0.5 * E * R
    k_r = beta * k_s * R * R
    angle = 0.0
    n_ramp = 10000  # applied slowly: a sudden torque would overshoot the plastic limit
    for k in range(30000):
        sol.update_neighbours()
        sol.compute_forces()
        st.torque[0, 1] += torque * min(1.0, (k + 1) / n_ramp)
        sol.advance()
        angle += st.angvel[0, 1] * sol.dt
    if fraction < 1:
        assert abs(st.angvel[0, 1]) < 1e-6
        assert angle == pytest.approx(torque / k_r, rel=0.02)
    else:
        assert angle > 100 * torque / k_r
        assert st.angvel[0, 1] > 0.1


def _confined_cluster(squeeze, seed=0, n_side=3, noise=1e-3):
    """A 3×3×3 lattice of equal spheres squeezed by ``squeeze·2R`` and by six walls."""
    rng = np.random.default_rng(seed)
    g = np.arange(n_side) * 2 * R * (1 - squeeze)
    pos = np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1).T
    gap = R * (1 - 2 * squeeze)  # wall overlap = sphere overlap: the lattice is in equilibrium
    walls = dem.box_walls(np.full(3, -gap), np.full(3, g[-1] + gap))
    pos = pos + rng.normal(scale=noise * R, size=pos.shape)
    return pos, walls, rng


def _drift_series(friction_deg, trapezoidal, fraction=0.9, seed=0, steps=100_000, checks=1):
    """Change of the energy in motion of the confined lattice, undamped, at ``checks``
    equally spaced times over the time of ``steps`` steps at 0.9·Δt_crit (steps of
    ``fraction``·Δt_crit): ``(E_k − E_0)/(E_0 − U_eq)``, each ``E`` the leapfrog energy
    averaged over 500 steps (each check's window adds its 500 steps)."""
    mats = dem.make_materials(E, 0.3, friction_deg, RHO)
    pos_eq, walls_eq, _ = _confined_cluster(0.02, noise=0.0)
    st_eq = dem.make_state(pos_eq, R, mats)
    nl_eq = dem.NeighbourList(0.2 * R)
    nl_eq.build(st_eq, walls_eq)
    u_eq = dem.elastic_energy(st_eq, mats, nl_eq, walls_eq)

    pos, walls, rng = _confined_cluster(0.02, seed=seed, noise=1e-4)
    st = dem.make_state(pos, R, mats, vel=rng.normal(scale=1e-4, size=pos.shape))
    nl = dem.NeighbourList(0.2 * R)
    nl.build(st, walls)
    dt = fraction * dem.critical_time_step(st, mats, nl, walls)
    sol = dem.DESolver(st, mats, walls, dt=dt, gravity=(0, 0, 0), trapezoidal=trapezoidal)

    def energy():
        sol.update_neighbours()
        sol.compute_forces()
        u = dem.elastic_energy(st, mats, sol.nl, walls)
        v0, w0 = st.vel.copy(), st.angvel.copy()
        sol.advance()
        return (u + 0.5 * np.sum(st.mass[:, None] * v0 * st.vel)
                + 0.5 * np.sum(st.inertia[:, None] * w0 * st.angvel))

    def window(n=500):
        return np.mean([energy() for _ in range(n)])

    e0 = window()
    in_motion = e0 - u_eq
    assert 1e-3 < in_motion < 1e-4 * u_eq  # a small oscillation about a prestressed state
    out = []
    for _ in range(checks):
        sol.step(int(round(steps * 0.9 / fraction)) // checks)
        out.append((window() - e0) / in_motion)
    assert sol.nl.n_builds == 1  # nothing moved far: the contact set stayed the same
    return np.array(out)


def _drift(friction_deg, trapezoidal, fraction=0.9, seed=0):
    """The change after the time of 1e5 steps at 0.9·Δt_crit (:func:`_drift_series`)."""
    return float(_drift_series(friction_deg, trapezoidal, fraction, seed)[-1])


@pytest.mark.parametrize(
    ("friction_deg", "trapezoidal", "bound"),
    [(0.0, False, 1e-4),  # normal springs only: the bound (measured 2.2e-6)
     (80.0, None, 1e-4),  # shear springs that never slide, the solver's choice for an
                          # undamped run (the trapezoidal increments): 5.0e-5
     (80.0, False, 2e-2)],  # the same, current-geometry increments: 1.16e-2, a known limit
    ids=["normal-springs", "shear-springs-undamped-default", "shear-springs-current-geometry"],
)
def test_energy_drift_undamped_at_0_9_of_stable_step(friction_deg, trapezoidal, bound):
    """Energy drift over 1e5 undamped steps at 0.9 of the stable step (eq. 21).

    Confined lattice, all contacts closed throughout: the discrete system is conservative.
    The energy of the leapfrog scheme at step n is ``½ Σ m v_{n-½}·v_{n+½} + ½ Σ I
    ω_{n-½}·ω_{n+½} + U(x_n)``, which the scheme conserves exactly for linear springs (the
    half-step kinetic energy alone oscillates by a factor up to 1/(1 − (ωΔt/2)²) at this
    step). The drift is taken relative to the energy *in motion*, ``E − U_eq`` with
    ``U_eq`` the springs' energy in the unperturbed (equilibrium) lattice: the lattice's
    prestress stores ~1e5 times more, and relative to the total even a damping of 1e-4
    that removes all motion would pass a 1e-4 bound. Without friction (normal springs
    only) the issue's 1e-4 holds, and with shear springs it holds on this seed with the
    increments taken by the trapezoidal rule, the solver's default for an undamped run
    (``geosim.dem.law``; on seeds 0–7 the change after 1e5 steps is up to 1.1e-4, a
    bounded fluctuation without trend: the 1e6-step test below). With the
    current-geometry increments of damped runs (``trapezoidal=False``) the shear springs' energy
    change has a part proportional to the spring force that the leapfrog's trapezoidal
    work does not match, and the energy in motion grows by ~1 % at these amplitudes
    (1e-5 m), ∝ Δt² and the square of the amplitude; see docs/validation_dem.md, Known
    limits.
    """
    assert abs(_drift(friction_deg, trapezoidal)) < bound


def test_undamped_energy_has_no_secular_drift_over_1e6_steps():
    """What the change between two instants does not separate: at 0.9·Δt_crit the energy
    in motion of an undamped lattice fluctuates about its start without a trend. Seed 1,
    the widest fluctuation of seeds 0–7, over 1e6 steps (40 checks): the least-squares
    trend is −6.9e-7 per 1e5 steps (at most 4.0e-6 over seeds 0–7) and every check lies
    within −1.1e-4 … +2.4e-4 (seeds 0–7: −1.7e-4 … +2.4e-4). The current-geometry
    increments on seed 0 trend by +0.16 per 1e5 steps and end at +180 %
    (docs/validation_dem.md, Known limits)."""
    d = np.r_[0.0, _drift_series(80.0, None, seed=1, steps=1_000_000, checks=40)]
    trend = np.polyfit(np.arange(d.size), d, 1)[0] * 4  # a check every 25,000 steps
    assert abs(trend) < 1e-5
    assert np.abs(d).max() < 5e-4


def test_undamped_runs_take_the_trapezoidal_increments():
    """The solver conserves energy where the scene asks for it: with no Cundall damping the
    default is the trapezoidal rule (the drift test above), with damping the cheaper
    current-geometry increments; an explicit choice wins either way."""
    pos, walls, _ = _confined_cluster(0.02)
    for damping, default in ((0.0, True), (0.2, False)):
        mats = dem.make_materials(E, 0.3, 30.0, RHO, damping=damping)
        assert dem.DESolver(dem.make_state(pos, R, mats), mats, walls).trapezoidal is default
        for chosen in (False, True):
            sol = dem.DESolver(dem.make_state(pos, R, mats), mats, walls, trapezoidal=chosen)
            assert sol.trapezoidal is chosen


@pytest.mark.parametrize("seed", [1, 5, 6])
def test_trapezoidal_energy_drift_at_0_7_of_stable_step(seed):
    """The trapezoidal increments' own defect: at 0.7·Δt_crit, over the same simulated
    time, the drift of the energy in motion stays below 1e-5 on the three seeds that drift
    most at 0.9·Δt_crit (measured 2.1e-6, 1.9e-6, 2.0e-6; at 0.9: 1.0e-4, 1.1e-4,
    1.1e-4). At 0.9 the drift of every seed is dominated by an effect of that step size
    (at most 3.3e-5 at 0.88, 0.89, 0.91, 0.92 and 0.95·Δt_crit; docs/validation_dem.md,
    Known limits). Before the twist of the shear history kept its length, each step
    gained a little energy and this drift was 1.5e-5 to 1.6e-5 on these seeds.
    """
    assert abs(_drift(80.0, True, fraction=0.7, seed=seed)) < 1e-5


def test_damped_settle_kinetic_energy_decays_monotonically():
    """A squeezed, shaken lattice with Cundall damping: windowed peak KE never grows."""
    mats = dem.make_materials(E, 0.3, 30.0, RHO, damping=0.2)
    pos, walls, rng = _confined_cluster(0.02)
    st = dem.make_state(pos, R * (1 + 0.02 * rng.random(len(pos))), mats,
                        vel=rng.normal(scale=0.05, size=pos.shape))
    sol = dem.DESolver(st, mats, walls, gravity=(0, 0, 0))
    peaks = []
    for _ in range(40):
        ke = []
        for _ in range(50):
            sol.step(1)
            ke.append(dem.kinetic_energy(st))
        peaks.append(max(ke))
    peaks = np.array(peaks)
    assert peaks[-1] < 1e-12 * peaks[0]
    above_roundoff = peaks[peaks > 1e-20 * peaks[0]]
    assert len(above_roundoff) > 5
    assert np.all(np.diff(above_roundoff) <= 0.0)
