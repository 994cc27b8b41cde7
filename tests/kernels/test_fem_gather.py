"""The nodal gathers: the fused call equals the three separate ones bit for bit, and a
gather equals the brute-force scatter sum."""

import numpy as np

from geosim.fem._dr_kernels import gather, gather_forces, incidence


def _setup(rng):
    n_nodes, n_hex, n_shell = 60, 40, 12
    conn = rng.integers(0, n_nodes, size=(n_hex, 8))
    sconn = rng.integers(0, 30, size=(n_shell, 4))
    rot_nodes = np.unique(sconn)
    rconn = np.searchsorted(rot_nodes, sconn)
    fe = rng.normal(size=(n_hex, 8, 3))
    sf = rng.normal(size=(n_shell, 4, 3))
    sm = rng.normal(size=(n_shell, 4, 3))
    return n_nodes, conn, sconn, rconn, len(rot_nodes), fe, sf, sm


def test_gather_is_the_scatter_sum():
    rng = np.random.default_rng(3)
    n_nodes, conn, _, _, _, fe, _, _ = _setup(rng)
    ptr, slots = incidence(conn, n_nodes)
    out = np.full((n_nodes, 3), np.nan)
    gather(fe, ptr, slots, out, False)
    ref = np.zeros((n_nodes, 3))
    np.add.at(ref, conn.reshape(-1), fe.reshape(-1, 3))
    assert np.allclose(out, ref, rtol=1e-14, atol=1e-14)


def test_fused_gather_equals_three_gathers_bitwise():
    rng = np.random.default_rng(4)
    n_nodes, conn, sconn, rconn, n_rot, fe, sf, sm = _setup(rng)
    ptr, slots = incidence(conn, n_nodes)
    sptr, sslots = incidence(sconn, n_nodes)
    rptr, rslots = incidence(rconn, n_rot)
    f_ref, m_ref = np.zeros((n_nodes, 3)), np.zeros((n_rot, 3))
    gather(fe, ptr, slots, f_ref, False)
    gather(sf, sptr, sslots, f_ref, True)
    gather(sm, rptr, rslots, m_ref, False)
    f, m = np.full((n_nodes, 3), np.nan), np.full((n_rot, 3), np.nan)
    gather_forces(fe, ptr, slots, sf, sptr, sslots, sm, rptr, rslots, f, m)
    assert np.array_equal(f, f_ref) and np.array_equal(m, m_ref)
