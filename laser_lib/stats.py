"""The study's one statistic: the interquartile mean (IQM) of per-seed values with its 95%
stratified-bootstrap CI (rliable, fixed random state: the same values give the same interval).
"""

from __future__ import annotations

import warnings
from typing import Iterable

import numpy as np

BOOTSTRAP_REPS = 2000  # stratified-bootstrap resamples for the CIs
BOOTSTRAP_SEED = 0  # fixed random state: the same curves give the same table


def iqm_ci(values: Iterable[float], reps: int = BOOTSTRAP_REPS) -> tuple[float, float, float]:
    """IQM of per-seed values and its 95% bootstrap CI: (iqm, low, high). NaN when empty."""
    from rliable import library as rly
    from rliable import metrics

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
            point, ci = rly.get_interval_estimates({"x": x[:, None]}, lambda s: np.array([metrics.aggregate_iqm(s)]),
                                                   reps=reps, random_state=np.random.RandomState(BOOTSTRAP_SEED))
    finally:
        np.random.set_state(saved)
    return float(point["x"][0]), float(ci["x"][0, 0]), float(ci["x"][1, 0])
