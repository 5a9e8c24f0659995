"""The study's statistics: the interquartile mean (IQM) of per-seed values with its 95%
stratified-bootstrap CI (rliable, fixed random state: the same values give the same interval);
one side's statistic by a study's rules (``side_statistic``: under 5 seeds in the second study the
mean and the seeds' range); and the curve figures' line and band per evaluation (``curve_bands``).
"""

from __future__ import annotations

import warnings
from typing import Callable, Iterable

import numpy as np
import pandas as pd

BOOTSTRAP_REPS = 2000  # stratified-bootstrap resamples for the CIs
BOOTSTRAP_SEED = 0  # fixed random state: the same curves give the same table


def iqm(scores: np.ndarray) -> float:
    """The interquartile mean of all entries of ``scores`` (any shape, finite): rliable's
    ``metrics.aggregate_iqm``, i.e. ``scipy.stats.trim_mean(scores, 0.25, axis=None)``, by the same
    NumPy calls (partition, then the mean of the middle slice), so bit for bit its value. Without
    scipy's NaN-policy and array-API wrapping (~0.5 ms a call): the bootstrap calls it once a
    resample, and that wrapping was ~80% of rebuilding a report (tests/test_analysis.py: equal)."""
    a = np.ravel(scores)
    lowercut = int(0.25 * a.shape[0])
    uppercut = a.shape[0] - lowercut
    return np.mean(np.partition(a, (lowercut, uppercut - 1))[lowercut:uppercut])


def iqm_ci(values: Iterable[float], reps: int = BOOTSTRAP_REPS,
           aggregate: Callable[[np.ndarray], float] = iqm) -> tuple[float, float, float]:
    """IQM of per-seed values and its 95% bootstrap CI: (iqm, low, high). NaN when empty.
    ``aggregate``: the IQM the bootstrap calls a resample (rliable's ``metrics.aggregate_iqm`` gives
    the same numbers, slower: the test and tools/bench_iqm.py compare the two)."""
    from rliable import library as rly

    x = np.asarray(list(values), dtype=float)
    x = x[np.isfinite(x)]
    if len(x) == 0:
        return (np.nan, np.nan, np.nan)
    if len(x) == 1:
        return (float(x[0]), float(x[0]), float(x[0]))
    # rliable 1.2's StratifiedBootstrap draws its resampling indices from NumPy's *global* RNG
    # (np.random.choice), ignoring random_state; so seed the global RNG here and restore it after.
    saved = np.random.get_state()
    np.random.seed(BOOTSTRAP_SEED)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)  # arch's random_state deprecation
            point, ci = rly.get_interval_estimates({"x": x[:, None]}, lambda s: np.array([aggregate(s)]),
                                                   reps=reps, random_state=np.random.RandomState(BOOTSTRAP_SEED))
    finally:
        np.random.set_state(saved)
    return float(point["x"][0]), float(ci["x"][0, 0]), float(ci["x"][1, 0])


def side_statistic(values: list[float], rules, reps: int = BOOTSTRAP_REPS) -> dict[str, float | str]:
    """One side's statistic over its seeds by ``rules`` (``ReportRules.interval``): with
    ``rules.ci_seeds`` seeds or more, the IQM and its 95% stratified-bootstrap CI, else the mean and
    the seeds' range; the mean, min and max beside either way."""
    x = np.asarray(values, dtype=float)
    estimate, interval = rules.interval(len(x))
    if estimate == "IQM":
        point, low, high = iqm_ci(x, reps=reps)
    else:
        point, low, high = float(x.mean()), float(x.min()), float(x.max())
    return {"estimate": estimate, "point": point, "interval": interval, "low": low, "high": high,
            "mean": float(x.mean()), "min": float(x.min()), "max": float(x.max())}


def curve_bands(curves: pd.DataFrame, reps: int = 500, rules=None) -> pd.DataFrame:
    """Per task x variant x env_steps: IQM over seeds and its 95% CI (the curve figures' data); by
    ``rules`` with ``named_intervals`` (the second study's), under ``rules.ci_seeds`` seeds the mean
    and the seeds' range instead (in the same columns: the figure's caption names them)."""
    rows = []
    for (task, variant, steps), g in curves.groupby(["task", "variant", "env_steps"], sort=True):
        if rules is not None and rules.named_intervals:
            side = side_statistic(list(g["return_mean"]), rules, reps=reps)
            iqm, lo, hi = side["point"], side["low"], side["high"]
        else:
            iqm, lo, hi = iqm_ci(g["return_mean"], reps=reps)
        rows.append({"task": task, "variant": variant, "env_steps": steps, "iqm": iqm, "ci_low": lo,
                     "ci_high": hi, "seeds": len(g)})
    return pd.DataFrame(rows)
