"""One scene description for the geosim/YADE side-by-side (JSON-serialisable dict).

Gravity deposition of N spheres (radii uniform in 0.8–1.2 × r_mean) into a square box,
linear law with friction, Cundall damping 0.2; optionally rolling resistance.
"""

from __future__ import annotations

import json

import numpy as np


def deposition_scene(n: int, r_mean: float = 0.01, seed: int = 0, rolling: bool = False) -> dict:
    rng = np.random.default_rng(seed)
    radius = r_mean * (0.8 + 0.4 * rng.random(n))
    solid = np.sum(4.0 / 3.0 * np.pi * radius**3)
    side = (solid / 0.6) ** (1.0 / 3.0)  # a settled packing about as high as it is wide
    s = 2.1 * radius.max()
    m = int(np.floor((side - 2 * radius.max()) / s)) + 1
    n_layers = int(np.ceil(n / m**2))
    g = radius.max() + s * np.arange(m)
    ij = np.array(np.meshgrid(g, g, indexing="ij")).reshape(2, -1).T
    pos = np.vstack([np.column_stack([ij, np.full(len(ij), radius.max() + k * s)])
                     for k in range(n_layers)])[:n]
    pos[:, :2] += rng.uniform(-0.02, 0.02, size=(n, 2)) * r_mean
    young = 3e7  # Pa: soft enough for a short deposition, overlaps stay ~0.2 % of r
    rho = 3070.0
    m_min = rho * 4 / 3 * np.pi * radius.min() ** 3
    k_max = young * radius.max()
    dt = (0.15 if rolling else 0.2) * 2 * np.sqrt(m_min / k_max)
    return dict(
        n=n, side=float(side), height=float(pos[:, 2].max() + 2 * r_mean),
        pos=pos.tolist(), radius=radius.tolist(),
        young=young, stiffness_ratio=0.5, friction_deg=30.0, density=rho, damping=0.2,
        rolling=rolling, rolling_stiffness=0.5 if rolling else 0.0,
        rolling_plastic=0.3 if rolling else 0.0,
        gravity=[0.0, 0.0, -9.81], dt=float(dt), skin=float(0.2 * r_mean),
    )


def mirror_tile(pos, radius, side, reps=(2, 1, 1)):
    """Tile a settled box packing by mirroring across its walls (no overlaps at seams)."""
    pos = np.asarray(pos, float)
    radius = np.asarray(radius, float)
    lo = np.zeros(3)
    size = np.array([side, side, 0.0])
    p, r = pos.copy(), radius.copy()
    for ax in range(2):
        for _ in range(int(np.log2(reps[ax]))):
            q = p.copy()
            edge = lo[ax] + size[ax]
            q[:, ax] = 2 * edge - q[:, ax]
            p = np.vstack([p, q])
            r = np.r_[r, r]
            size[ax] *= 2
    return p, r, size[:2]


def save(scene: dict, path: str) -> None:
    with open(path, "w") as f:
        json.dump(scene, f)
