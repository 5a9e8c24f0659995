"""Benchmark: the report's bootstrap intervals with rliable's IQM (before) against stats.iqm (after).

Both in this process, on the same inputs (5 sides of 3-5 seeds, 2,000 resamples, as the report
draws them); prints each time, the ratio, and whether the intervals are identical (they must be:
stats.iqm is the same computation without scipy's wrapping).

    .venv/bin/python tools/bench_iqm.py
"""

from __future__ import annotations

import time
import warnings

import numpy as np
from rliable import library as rly
from rliable import metrics

from laser_lib import stats


def rliable_iqm_ci(x: np.ndarray, reps: int) -> tuple[float, float, float]:
    """stats.iqm_ci as it was: the same seeding, rliable's own aggregate_iqm."""
    saved = np.random.get_state()
    np.random.seed(stats.BOOTSTRAP_SEED)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        point, ci = rly.get_interval_estimates({"x": x[:, None]}, lambda s: np.array([metrics.aggregate_iqm(s)]),
                                               reps=reps, random_state=np.random.RandomState(stats.BOOTSTRAP_SEED))
    np.random.set_state(saved)
    return float(point["x"][0]), float(ci["x"][0, 0]), float(ci["x"][1, 0])


def main() -> None:
    rng = np.random.default_rng(1)
    sides = [rng.normal(size=n) * 100 for n in (3, 5, 3, 5, 3)]
    timed = {}
    for name, fn in (("rliable aggregate_iqm", rliable_iqm_ci), ("stats.iqm", stats.iqm_ci)):
        start = time.perf_counter()
        timed[name] = ([fn(x, stats.BOOTSTRAP_REPS) for x in sides], time.perf_counter() - start)
        print(f"{name}: {timed[name][1]:.2f} s for {len(sides)} intervals x {stats.BOOTSTRAP_REPS} resamples")
    (before, t_before), (after, t_after) = timed.values()
    print(f"ratio before/after: {t_before / t_after:.2f}; intervals identical: {before == after}")


if __name__ == "__main__":
    main()
