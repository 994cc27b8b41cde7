"""Progress of a stage on the terminal: step, steps/s, unbalanced force, time to equilibrium."""

from __future__ import annotations

import math
import sys
import time


class StageProgress:
    """A callable for :meth:`CoupledLoop.run`'s ``progress`` that prints a status line.

    On a terminal the line is redrawn in place at most every ``every`` seconds; otherwise
    (a log file) a line is printed every ``every_log`` seconds. The time to equilibrium is
    estimated from the recent exponential decay of the unbalanced-force ratio towards the
    tolerance (shown as '?' while the ratio is not decreasing).
    """

    def __init__(self, label: str, force_tol: float, stream=None, every: float = 0.5,
                 every_log: float = 10.0):
        self.label, self.tol = label, force_tol
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.every = every if self.tty else every_log
        self.t0 = time.perf_counter()
        self.last = 0.0
        self.hist: list[tuple[int, float, float]] = []
        self.shown = False
        self.offset = 0  # steps of the earlier runs of the same stage
        self.prev = 0
        #: what part of the stage is running (e.g. 'release 50 %'), shown after the label
        self.detail = ""

    def eta(self) -> float:
        """Seconds to reach the tolerance from the decay over the last checks (inf if none)."""
        if len(self.hist) < 3:
            return math.inf
        (_, t0, r0), (_, t1, r1) = self.hist[max(0, len(self.hist) - 10)], self.hist[-1]
        if not (r1 > 0 and r0 > r1 and t1 > t0):
            return math.inf
        rate = (math.log(r0) - math.log(r1)) / (t1 - t0)  # 1/s
        return max(0.0, (math.log(r1) - math.log(self.tol)) / rate)

    #: receives the FE and DE ratios apart (:meth:`CoupledLoop.run`)
    split = True

    def __call__(self, step: int, ratio: float, energy_ratio: float, fe: float | None = None,
                 de: float | None = None, de_tol: float | None = None) -> None:
        if step < self.prev:  # a stage run in parts (settling, release levels): count on
            self.offset += self.prev
        self.prev = step
        step += self.offset
        now = time.perf_counter() - self.t0
        if math.isfinite(ratio) and ratio > 0:
            self.hist.append((step, now, ratio))
        if now - self.last < self.every:
            return
        self.last = now
        rate = step / now if now > 0 else 0.0
        eta = self.eta()
        eta_s = "?" if not math.isfinite(eta) else f"{eta:.0f} s"
        label = f"{self.label} ({self.detail})" if self.detail else self.label
        if fe is not None and de is not None and de_tol:
            force = (f"unbalanced force FE {fe:.2e} (target {self.tol:.0e}), "
                     f"DE {de:.2e} ({de_tol:.0e})")
        else:
            force = f"unbalanced force {ratio:.2e} (target {self.tol:.0e})"
        line = f"{label}: step {step:,}, {rate:,.0f} steps/s, {force}, equilibrium in ~{eta_s}"
        if self.tty:
            self.stream.write("\r" + line.ljust(100))
        else:
            self.stream.write(line + "\n")
        self.stream.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown and self.tty:
            self.stream.write("\n")
            self.stream.flush()
