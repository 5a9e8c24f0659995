"""Benchmark: the report's bootstrap intervals with rliable's IQM (before) against stats.iqm (after).

Both in this process, on the same inputs (5 sides of 3-5 seeds, 2,000 resamples, as the report
draws them); prints each time, the ratio, and whether the intervals are identical (they must be:
stats.iqm is the same computation without scipy's wrapping).

    .venv/bin/python tools/bench_iqm.py
"""

from __future__ import annotations

import time

import numpy as np
from rliable import metrics

from laser_lib import stats


def main() -> None:
    rng = np.random.default_rng(1)
    sides = [rng.normal(size=n) * 100 for n in (3, 5, 3, 5, 3)]
    timed = {}
    for name, aggregate in (("rliable aggregate_iqm", metrics.aggregate_iqm), ("stats.iqm", stats.iqm)):
        start = time.perf_counter()
        timed[name] = ([stats.iqm_ci(x, stats.BOOTSTRAP_REPS, aggregate) for x in sides], time.perf_counter() - start)
        print(f"{name}: {timed[name][1]:.2f} s for {len(sides)} intervals x {stats.BOOTSTRAP_REPS} resamples")
    (before, t_before), (after, t_after) = timed.values()
    print(f"ratio before/after: {t_before / t_after:.2f}; intervals identical: {before == after}")


if __name__ == "__main__":
    main()
