"""The progress line says which part of a stage runs and the tolerance it is held to."""

import io

from geosim.solver.progress import StageProgress


def test_line_names_the_part_and_its_tolerance():
    out = io.StringIO()
    bar = StageProgress("stage 2/9 excavate", 1e-4, stream=out, every_log=0.0)
    bar.detail = "support 50 % released"
    bar.tol = 1e-3
    for k, r in ((50, 1e-2), (100, 5e-3), (150, 2.5e-3)):
        bar(k, r, 0.0)
    last = out.getvalue().splitlines()[-1]
    assert last.startswith("stage 2/9 excavate (support 50 % released): step 150")
    assert "(target 1e-03)" in last


def test_steps_count_on_across_the_runs_of_a_stage():
    out = io.StringIO()
    bar = StageProgress("stage 2/9 excavate", 1e-4, stream=out, every_log=0.0)
    bar(400, 1e-2, 0.0)
    bar(50, 1e-2, 0.0)  # the next release starts its own count
    assert "step 450," in out.getvalue().splitlines()[-1]


def test_a_coupled_line_says_which_ratio_holds_the_stage():
    out = io.StringIO()
    bar = StageProgress("stage 1/9 initial", 1e-4, stream=out, every_log=0.0)
    bar(50, 2.8e-3, 0.0, fe=6.0e-5, de=2.8e-2, de_tol=1e-2)
    last = out.getvalue().splitlines()[-1]
    assert "FE 6.00e-05 (target 1e-04), DE 2.80e-02 (1e-02)" in last
