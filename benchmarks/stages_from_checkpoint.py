"""Run other stages on the model of a checkpoint: one staging against another from one state.

    python benchmarks/stages_from_checkpoint.py RUN/ck_after_initial.pkl OUT \
        '[{"kind": "excavate", "method": "contraction", "volume_loss": 0.01}, {"kind": "line"}]'

The checkpoint's model (for instance a paper-scale run's after ``initial``, an hour of
work) runs the given stages in order through ``geosim.stages.tunnel.run_one``; after each,
the model is pickled as ``OUT_<stage>.pkl`` in the checkpoint's own layout, which
``benchmarks/lining_along_axis.py OUT_line.pkl --sections 41`` reads. The stages are
validated as a scene's ``stages`` are (same fields, same errors). Used for the
contraction comparison at paper scale in docs/validation.md.
"""

from __future__ import annotations

import json
import pickle
import sys
import time

from pydantic import TypeAdapter

from geosim.scene.model import TunnelScene
from geosim.stages.tunnel import run_one


def main(src: str, out: str, stages_json: str) -> None:
    stages = TypeAdapter(TunnelScene.model_fields["stages"].annotation).validate_python(
        json.loads(stages_json))
    t0 = time.perf_counter()
    with open(src, "rb") as f:
        ck = pickle.load(f)
    done = [line["name"] for line in ck.lines]
    print(f"{src}: after {done[-1] if done else 'nothing'}, loaded in "
          f"{time.perf_counter() - t0:.0f} s", flush=True)
    for st in stages:
        if st.kind == "void":
            raise SystemExit("void stages: run them with geosim run --resume")
        t = time.perf_counter()
        rec = run_one(ck.tm, st, None)
        r = rec.result
        print(f"{st.kind}: converged {r.converged}, {r.steps} steps, "
              f"{time.perf_counter() - t:.0f} s, {rec.notes}", flush=True)
        ck.lines = [*ck.lines, {"name": rec.name}]
        with open(f"{out}_{rec.name}.pkl", "wb") as f:
            pickle.dump(ck, f, protocol=pickle.HIGHEST_PROTOCOL)


if __name__ == "__main__":
    if len(sys.argv) != 4:
        raise SystemExit(__doc__)
    main(*sys.argv[1:])
