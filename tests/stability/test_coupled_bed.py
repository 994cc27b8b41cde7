"""A dense bed of 2,420 spheres settled on a simply supported shell plate: the force the
facets pass to the plate's nodes equals the bed's weight (the side walls are frictionless,
so they carry none of it).

The bed is still settling after 16,000 steps: the plate force there was -0.36 % off the
weight on one trajectory and -0.66 % / -0.73 % when one sphere started 1e-12 / 1e-9 m
elsewhere (its mean over 1,000 steps -0.53 % to -0.54 % on all three), so a rounding-level
change could fail a 0.5 % test taken there. After 24,000 steps the mean over the last 1,000
is -0.08 % and -0.10 % on the first and the last of those trajectories. On another
machine (AMD EPYC, numba 0.68, 2026-12-22) the same scene was slower to settle: the mean
over 1,000 steps was -0.52 % after 23,000 steps, -0.45 % after 20,000, -0.33 % after
25,000, -0.08 % after 30,000 and -0.01 % after 35,000; the test therefore settles for
32,000 steps."""

from __future__ import annotations

import pytest

from geosim.bench.interface import bed_on_plate  # the benchmark's scene


@pytest.fixture(scope="module")
def settled():
    loop = bed_on_plate()
    res = loop.run(2e-3, 1e-4, 32_000, check_every=100)
    plate = []
    for _ in range(1000):
        loop.step()
        plate.append(-float(loop._f_add[:, 2].sum()))
    return loop, res, sum(plate) / len(plate)


def test_force_on_the_plate_equals_the_bed_weight(settled):
    loop, res, on_plate = settled
    s = loop.de.state
    assert s.n >= 2000 and s.active.all()
    weight = 9.81 * float(s.mass.sum())
    assert on_plate == pytest.approx(weight, rel=5e-3), res
    # the walls are frictionless: no vertical force on them
    assert abs(loop.de.walls.out_force[:, 2]).max() < 1e-9 * weight
