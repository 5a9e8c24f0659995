"""Run curves: one run's ``curve.csv`` checked whole, and an experiment's finished runs' curves in
one tidy table (one row per run x evaluation); an experiment's curves with the baseline runs it
shares with others (``study_curves``: Exp1's original space is the experts', Exp3's is Exp1's).

A curve is read only from a finished run (``runrecord.finished_run``), so tables and figures never
mix partial curves with finished ones.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from laser_lib.runrecord import finished_run

# Columns every curve row needs (agents.CURVE_COLUMNS has more): the analysis groups and orders by them.
CURVE_KEYS = ("run_id", "task", "variant", "seed", "env_steps", "return_mean")


def read_curve(path: str | Path, keys: tuple[str, ...] = CURVE_KEYS) -> pd.DataFrame:
    """One run's curve.csv; raises ValueError naming the file when it is not a whole curve (not CSV,
    a key column missing, or a row without a key value or with a fractional env step: a line cut
    short). A curve's checksum, where its run recorded one, is checked by ``finished_run``; this
    check also covers curves without one (an expert run records its policy and data, not its curve).
    ``keys``: the columns the caller reads, which every row must have."""
    path = Path(path)
    try:
        curve = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as err:
        raise ValueError(f"{path}: malformed curve ({' '.join(str(err).split())})") from None
    missing = [c for c in keys if c not in curve]
    if missing:
        raise ValueError(f"{path}: malformed curve: no column(s) {missing}")
    steps = pd.to_numeric(curve["env_steps"], errors="coerce")
    bad = curve[list(keys)].isna().any(axis=1) | (steps % 1 != 0)
    if bad.any():
        lines = [int(i) + 2 for i in np.flatnonzero(bad.to_numpy())]  # header is line 1
        raise ValueError(f"{path}: malformed curve: line(s) {lines[:5]} lack a value of {list(keys)} or "
                         "have a fractional env_steps (a line cut short?)")
    return curve


def load_curves(results: str | Path, experiment: str) -> pd.DataFrame:
    """All finished runs' ``<results>/<experiment>/*/curve.csv`` in one DataFrame (empty frame if
    none). Runs still training, interrupted, failed or damaged are left out (``sweep status`` shows
    them), so tables and figures never mix partial curves with finished ones."""
    paths = sorted(p for p in Path(results, experiment).glob("*/curve.csv") if finished_run(p.parent))
    frames = [read_curve(p) for p in paths]
    if not frames:
        return pd.DataFrame()
    curves = pd.concat(frames, ignore_index=True)
    curves.insert(0, "experiment", experiment)
    return curves


def original_space_curves(results: Path) -> pd.DataFrame:
    """Exp1's original-space curves: the offline experiment's 'original' runs, and for a task that
    has none there, its expert runs (the study trains its experts as Exp1's original-space runs:
    same SAC settings and seeds, ``params/experts.yaml``), labelled as the offline experiment's."""
    offline = load_curves(results, "offline")
    own = offline[offline["variant"] == "original"] if not offline.empty else offline
    experts = load_curves(results, "experts")
    if not experts.empty:
        experts = experts[(experts["variant"] == "original")]
        if not own.empty:
            experts = experts[~experts["task"].isin(own["task"].unique())]
        own = pd.concat([own, experts.assign(experiment="offline")], ignore_index=True)
    return own


def study_curves(results: Path, experiment: str) -> pd.DataFrame:
    """An experiment's curves. Exp1 (offline) takes its original-space baseline from the expert runs
    where it has no runs of its own; Exp3 (online) takes Exp1's original-space runs as baseline."""
    curves = load_curves(results, experiment)
    if experiment in ("offline", "online") and not curves.empty:
        base = original_space_curves(results)
        if not base.empty:
            base = base[base["task"].isin(curves["task"].unique())]
            if experiment == "offline" and "variant" in curves:
                have = set(curves.loc[curves["variant"] == "original", "task"])
                base = base[~base["task"].isin(have)]
            curves = pd.concat([curves, base.assign(experiment=experiment)], ignore_index=True)
    return curves
