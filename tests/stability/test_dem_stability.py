"""Hard cases for the DE solver: fast impacts, large initial overlaps, lost spheres,
radius ratio 10."""

from __future__ import annotations

import numpy as np
import pytest

import geosim.dem as dem
from geosim.errors import ConfigError, SolverError

E, R, RHO = 1e8, 0.1, 2000.0


def test_impact_at_100x_settling_speed_does_not_tunnel():
    """A sphere hits a wall at 100 × √(2 g r): it comes back, never crosses the plane,
    and leaves with no more energy than the step's contact-onset error allows. The
    stiffness is such that the analytic peak overlap v0·√(m/k) is 0.4 r."""
    e_stiff = 1e9
    mats = dem.make_materials(e_stiff, 0.3, 30.0, RHO)
    v_settle = np.sqrt(2 * 9.81 * R)
    v0 = 100 * v_settle
    st = dem.make_state([[0, 0, 3 * R]], R, mats, vel=[[0, 0, -v0]])
    walls = dem.Walls([[0, 0, 0]], [[0, 0, 1]], np.zeros(3), 0)
    sol = dem.DESolver(st, mats, walls, gravity=(0, 0, 0))
    m = st.mass[0]
    k_n = e_stiff * R
    omega_dt = np.sqrt(k_n / m) * sol.dt
    z_min = np.inf
    for _ in range(400):
        sol.step(1)
        z_min = min(z_min, st.pos[0, 2])
    assert np.all(np.isfinite(st.pos))
    assert z_min > 0.0  # the centre never passed the wall
    # overlap peak close to the analytic v0·√(m/k)
    assert R - z_min == pytest.approx(v0 * np.sqrt(m / k_n), rel=0.1)
    assert st.vel[0, 2] > 0
    assert st.vel[0, 2] <= v0 * np.sqrt(1 + omega_dt**2)


def test_initial_overlaps_of_20_percent_push_apart_without_exploding():
    """Spacing 1.8 r (overlap 0.2 r): no speed above the energy bound √(2U₀/m)."""
    mats = dem.make_materials(E, 0.3, 30.0, RHO, damping=0.1)
    g = np.arange(4) * 1.8 * R
    pos = np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1).T
    st = dem.make_state(pos, R, mats)
    sol = dem.DESolver(st, mats, gravity=(0, 0, 0))
    u0 = dem.elastic_energy(st, mats, sol.nl)
    v_bound = np.sqrt(2 * u0 / st.mass.min())
    v_max = 0.0
    for _ in range(100):
        sol.step(20)
        v_max = max(v_max, np.linalg.norm(st.vel, axis=1).max())
    assert np.all(np.isfinite(st.pos))
    assert 0 < v_max <= v_bound
    assert dem.kinetic_energy(st) + dem.elastic_energy(st, mats, sol.nl) <= u0
    d = np.linalg.norm(st.pos[:, None] - st.pos[None], axis=2) + 10 * np.eye(st.n)
    assert d.min() > 2 * R  # all overlaps released


def test_spheres_leaving_the_domain_are_removed_and_counted():
    mats = dem.make_materials(E, 0.3, 30.0, RHO)
    rng = np.random.default_rng(1)
    pos = rng.random((30, 3)) * 2.0 + 1.0
    vel = np.zeros((30, 3))
    vel[:10] = rng.normal(size=(10, 3)) * 50.0  # these fly out
    st = dem.make_state(pos, 0.05, mats, vel=vel)
    sol = dem.DESolver(st, mats, gravity=(0, 0, 0), domain=([0, 0, 0], [4, 4, 4]))
    sol.step(20000)
    out = ~np.all((st.pos >= 0) & (st.pos <= 4), axis=1)
    inside_ids = st.ids[~out]
    assert sol.n_removed == np.count_nonzero(out) > 0
    assert not np.any(st.active[out])
    assert np.all(st.active[~out])
    assert np.all(np.isfinite(st.pos)) and np.all(np.isfinite(st.vel))
    assert np.all(inside_ids >= 0)
    assert dem.kinetic_energy(st) == pytest.approx(0.5 * np.sum(st.mass[~out][:, None]
                                                                * st.vel[~out] ** 2))


def test_radius_ratio_10_deposition_is_stable_and_search_stays_local():
    """One sphere 10 × larger among small ones, settled under gravity in a box."""
    mats = dem.make_materials(E, 0.3, 30.0, RHO, damping=0.3)
    rng = np.random.default_rng(2)
    r_s = 0.02
    n = 600
    pos = np.column_stack([rng.random(n) * 0.5, rng.random(n) * 0.5, 0.45 + rng.random(n)])
    pos = np.vstack([[0.25, 0.25, 0.25], pos])
    radius = np.r_[10 * r_s, r_s * (1 + 0.1 * rng.random(n))]
    st = dem.make_state(pos, radius, mats)
    walls = dem.box_walls([0, 0, 0], [0.5, 0.5, 3.0])
    sol = dem.DESolver(st, mats, walls, domain=([-0.1, -0.1, -0.1], [0.6, 0.6, 3.1]))
    rep = sol.run(6000, unbalanced_tol=0.05, check_every=200)
    assert np.all(np.isfinite(st.pos))
    assert sol.n_removed == 0
    # no small sphere sits inside the big one
    big = int(np.flatnonzero(st.radius == radius.max())[0])
    d = np.linalg.norm(st.pos - st.pos[big], axis=1)
    small = np.arange(st.n) != big
    assert np.min(d[small] - st.radius[small] - st.radius[big]) > -0.2 * r_s
    # candidates per small sphere stay few: the grid is sized by the small spheres
    counts = np.bincount(np.r_[sol.nl.pair_i, sol.nl.pair_j], minlength=st.n)
    assert np.median(counts[small]) < 20
    assert rep.steps > 0


@pytest.mark.parametrize(
    ("kwargs", "expected"),
    [
        # stiffness: the contact modulus k_n (Table III) and α = k_s/k_n
        (dict(young=0.0), "materials.young[0]: must be > 0, got 0.0"),
        (dict(young=-1.0), "materials.young[0]: must be > 0, got -1.0"),
        (dict(young=[E, 0.0]), "materials.young[1]: must be > 0, got 0.0"),
        (dict(young=np.nan), "materials.young[0]: must be finite, got nan"),
        (dict(stiffness_ratio=0.0), "materials.stiffness_ratio[0]: must be > 0, got 0.0"),
        (dict(stiffness_ratio=-0.5), "materials.stiffness_ratio[0]: must be > 0, got -0.5"),
        # density
        (dict(density=0.0), "materials.density[0]: must be > 0, got 0.0"),
        (dict(density=-2000.0), "materials.density[0]: must be > 0, got -2000.0"),
        (dict(density=np.inf), "materials.density[0]: must be finite, got inf"),
        # friction angle in [0°, 90°)
        (dict(friction_deg=90.0), "materials.friction_angle[0]: must be in [0°, 90°), got 90.0"),
        (dict(friction_deg=120.0), "materials.friction_angle[0]: must be in [0°, 90°), got 120.0"),
        (dict(friction_deg=-1.0), "materials.friction_angle[0]: must be in [0°, 90°), got -1.0"),
        (dict(friction_deg=np.nan), "materials.friction_angle[0]: must be in [0°, 90°), got nan"),
        # Cundall damping in [0, 1)
        (dict(damping=1.0), "materials.damping[0]: must be in [0, 1), got 1.0"),
        (dict(damping=1.5), "materials.damping[0]: must be in [0, 1), got 1.5"),
        (dict(damping=-0.1), "materials.damping[0]: must be in [0, 1), got -0.1"),
        # rolling resistance β, η >= 0
        (dict(rolling_stiffness=-1.0), "materials.rolling_stiffness[0]: must be in [0, inf), got -1.0"),
        (dict(rolling_plastic=-0.1), "materials.rolling_plastic[0]: must be in [0, inf), got -0.1"),
    ],
)
def test_bad_material_input_names_the_field_and_value(kwargs, expected):
    base = dict(young=E, stiffness_ratio=0.3, friction_deg=30.0, density=RHO)
    base.update(kwargs)
    with pytest.raises(ConfigError) as info:
        dem.make_materials(**base)
    assert str(info.value) == expected


@pytest.mark.parametrize("good", [dict(friction_deg=0.0), dict(friction_deg=89.9),
                                  dict(damping=0.0), dict(damping=0.99)])
def test_material_bounds_are_half_open(good):
    """The ends that belong to [0°, 90°) and [0, 1) are accepted."""
    base = dict(young=E, stiffness_ratio=0.3, friction_deg=30.0, density=RHO)
    base.update(good)
    dem.make_materials(**base)


@pytest.mark.parametrize(
    ("radius", "expected"),
    [(0.0, "spheres.radius[1]: must be > 0, got 0.0"),
     (-0.1, "spheres.radius[1]: must be > 0, got -0.1"),
     (np.nan, "spheres.radius[1]: must be finite, got nan")],
)
def test_bad_radius_names_the_field(radius, expected):
    mats = dem.make_materials(E, 0.3, 30.0, RHO)
    with pytest.raises(ConfigError) as info:
        dem.make_state([[0, 0, 0], [1, 0, 0]], [0.1, radius], mats)
    assert str(info.value) == expected


def test_time_step_above_bound_is_refused():
    """Eq. 21 for two spheres on a normal spring is exact, 2·√(m*/K_n); above it: error."""
    mats = dem.make_materials(E, 0.02, 30.0, RHO)
    st = dem.make_state([[0, 0, 0], [0.19, 0, 0]], R, mats)
    nl = dem.NeighbourList(0.02)
    nl.build(st)
    crit = dem.critical_time_step(st, mats, nl)
    m_star = 0.5 * st.mass[0]
    assert crit == pytest.approx(2 * np.sqrt(m_star / (E * R)), rel=1e-12)
    with pytest.raises(SolverError, match="above the stable DE time step"):
        dem.DESolver(st, mats, dt=1.01 * crit, gravity=(0, 0, 0))
    with pytest.raises(ConfigError, match="dem.dt"):
        dem.DESolver(st, mats, dt=-1.0, gravity=(0, 0, 0))
    dem.DESolver(st, mats, dt=0.99 * crit, gravity=(0, 0, 0))
