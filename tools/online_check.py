"""Issue 17's check of an online LASER run: did the space hold together, and how did SAC do in it?

For each ``--pair online_run_dir:original_run_dir`` (same task, same seed), up to ``--budget`` env
steps (the runs may be longer or still training: their curve.csv so far is read): the online
LASER's reconstruction loss (``laser_rec``, standardised units: below the action dimension means
it reconstructs) and KL per latent dim after the warm-up, the share of the actor's action entries at
the box's edge, and both runs' evaluation returns. Writes ``results/measurements/online_check.md``
(cut at the budget) and ``online_check_<task>.png`` (return curves; rec; KL per dim: the whole
curves so far, the budget marked).

    .venv/bin/python tools/online_check.py --budget 200000 \\
        --pair results/literal/online/wipe-online-s0:results/literal/experts/wipe-s0 \\
        --pair results/literal/online/door-online-s0:results/literal/experts/door-s0
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from laser_lib.online_plots import kl_per_dim  # noqa: E402


def check(online: pd.DataFrame, original: pd.DataFrame, budget: int) -> dict:
    """One row of the table for a pair of curves cut at ``budget`` env steps."""
    online, original = online[online["env_steps"] <= budget], original[original["env_steps"] <= budget]
    trained = online.dropna(subset=["laser_rec"])  # evaluations after the LASER's warm-up
    kl = kl_per_dim(trained).drop(columns="env_steps")
    return {"task": online["task"].iloc[0], "seed": int(online["seed"].iloc[0]), "budget": budget,
            "online_reached": int(online["env_steps"].max()), "original_reached": int(original["env_steps"].max()),
            "laser_rec_max": trained["laser_rec"].max(), "laser_rec_last": trained["laser_rec"].iloc[-1],
            "kl_per_dim_max": kl.to_numpy().max(), "kl_per_dim_last": ";".join(f"{v:.3g}" for v in kl.iloc[-1]),
            "edge_frac_last": trained["laser_edge_frac"].iloc[-1],
            "online_return_last": online["return_mean"].iloc[-1], "original_return_last": original["return_mean"].iloc[-1],
            "online_return_max": online["return_mean"].max(), "original_return_max": original["return_mean"].max()}


def plot(online: pd.DataFrame, original: pd.DataFrame, budget: int, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from laser_lib.captions import save_png

    # the whole curves so far, the budget marked: the table is cut there, the figure shows what came after
    task, seed = online["task"].iloc[0], int(online["seed"].iloc[0])
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.9))
    for curve, label in ((online, "online LASER"), (original, "original space")):
        axes[0].plot(curve["env_steps"], curve["return_mean"], "o-", ms=3, label=label)
    axes[0].set(title=f"{task}: return (one run each, seed {seed})", xlabel="env steps", ylabel="return (one run)")
    axes[0].legend(fontsize=8)
    trained = online.dropna(subset=["laser_rec"])
    axes[1].plot(trained["env_steps"], trained["laser_rec"], "o-", ms=3)
    axes[1].axhline(10, color="k", ls="--", lw=0.8, label="issue 17's bound (10)")
    axes[1].set(title="LASER reconstruction loss", xlabel="env steps", ylabel="laser_rec (standardised)", yscale="log")
    axes[1].legend(fontsize=8)
    kl = kl_per_dim(trained)
    for col in kl.columns[1:]:
        axes[2].plot(kl["env_steps"], kl[col], "o-", ms=3, label=col)
    axes[2].set(title="KL per latent dim", xlabel="env steps", ylabel="nats")
    axes[2].legend(fontsize=7)
    for ax in axes:
        ax.axvline(budget, color="grey", ls=":", lw=1)
        ax.grid(alpha=0.3)
        ax.xaxis.set_major_formatter(plt.FuncFormatter(lambda x, _: f"{x / 1e3:g}k" if x else "0"))
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    episodes = int(online["episodes"].iloc[-1])
    each = f"{episodes} deterministic episode{'s' if episodes != 1 else ''} each"
    fig.text(0.01, 0.01, f"Evaluations ({each}) of one online-LASER "
             f"run and the original-space run of the same seed and SAC settings, as far as each has trained; the dotted "
             f"line is the check's budget ({budget:,} env steps), where its table is cut. LASER losses are means over "
             "the replay batches of its updates since the previous evaluation.",
             fontsize=7.5, wrap=True, va="bottom")
    save_png(fig, path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=200_000)
    parser.add_argument("--pair", action="append", required=True, help="online_run_dir:original_run_dir")
    parser.add_argument("--out", default=str(ROOT / "results" / "measurements"))
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for pair in args.pair:
        online_dir, original_dir = (Path(p) for p in pair.split(":", 1))
        online, original = (pd.read_csv(d / "curve.csv") for d in (online_dir, original_dir))
        if online["task"].iloc[0] != original["task"].iloc[0]:
            raise ValueError(f"{pair}: the runs are of different tasks")
        rows.append(check(online, original, args.budget))
        plot(online, original, args.budget, out / f"online_check_{rows[-1]['task']}.png")
    table = pd.DataFrame(rows)
    lines = [f"# Online LASER check (`tools/online_check.py`, budget {args.budget:,} env steps)", "",
             "| " + " | ".join(table.columns) + " |", "|" + "---|" * len(table.columns)]
    lines += ["| " + " | ".join(f"{v:.4g}" if isinstance(v, (float, np.floating)) else str(v) for v in r) + " |"
              for r in table.itertuples(index=False)]
    (out / "online_check.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
