"""Figures of the online LASER's own health, read from a run's curve (paper Sec. IV-C, Exp3).

``plot_laser_space(curve)`` shows, per evaluation, what ``OnlineLaserSAC.pop_laser_log`` wrote to
curve.csv (laser_lib/online.py, module docstring): the KL of each latent dim (Eq. 3; a dim near 0
is unused, a dim growing without bound means the encoder is leaving the prior), the share of the
actor's action entries at the action box's edge, the latent box with the policy's action shift
at each box refit, and the normalisers' smallest action and robot-state std (Eq. 1 weighs an action
entry by 1/std^2: a collapsing std is the first study's Wipe divergence, laser_lib/online.py; curves
written before those columns existed leave that panel empty). The Eq. 1-3 totals are in
``analysis.plot_online_losses``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from laser_lib.captions import save_png


def kl_per_dim(curve: pd.DataFrame) -> pd.DataFrame:
    """The ";"-joined ``laser_kl_dims`` column as a frame: env_steps plus one column per latent
    dim (``kl_0`` ... ``kl_{k-1}``); rows without LASER updates are dropped."""
    rows = curve.dropna(subset=["laser_kl_dims"]) if "laser_kl_dims" in curve else curve.iloc[:0]
    dims = [np.asarray(str(v).split(";"), float) for v in rows.get("laser_kl_dims", [])]
    k = max((len(d) for d in dims), default=0)
    out = pd.DataFrame(dims, columns=[f"kl_{j}" for j in range(k)], index=rows.index)
    return pd.concat([rows[["env_steps"]], out], axis=1).reset_index(drop=True)


def plot_laser_space(curve: pd.DataFrame, path: str | Path | None = None):
    """Four panels: KL per latent dim, action-edge share, latent box half-width (+ refit shift),
    the normalisers' smallest std."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(17, 3.2))
    kl = kl_per_dim(curve)
    if kl.shape[1] <= 1:
        for ax in axes:
            ax.set_title("no online LASER in this run")
        return _finish(fig, path)
    for col in kl.columns[1:]:
        axes[0].plot(kl["env_steps"], kl[col], "o-", label=col)
    axes[0].set(xlabel="env steps", ylabel="KL to N(0, 1) (nats)", title="Eq. 3 per latent dim")
    axes[0].legend(fontsize=7)
    axes[1].plot(curve["env_steps"], curve["laser_edge_frac"], "o-")
    axes[1].set(xlabel="env steps", ylabel="share of action entries", ylim=(0, 1),
                title="actor's actions at the box edge (|a| >= 0.99)")
    axes[2].plot(curve["env_steps"], curve["laser_box_halfwidth"], "o-", label="box half-width")
    axes[2].plot(curve["env_steps"], curve["laser_refit_shift"], "s", label="mean |da| at a refit")
    axes[2].set(xlabel="env steps", title="latent box and the policy's shift at refits")
    axes[2].legend(fontsize=7)
    for col, label in (("laser_action_std_min", "action"), ("laser_state_std_min", "robot state")):
        if col in curve and curve[col].notna().any():
            axes[3].semilogy(curve["env_steps"], curve[col], "o-", label=f"{label} (smallest std)")
    axes[3].set(xlabel="env steps", title="normalisers (Eq. 1 weight = 1 / action std^2)")
    if axes[3].lines:
        axes[3].legend(fontsize=7)
    return _finish(fig, path)


def _finish(fig, path: str | Path | None):
    fig.tight_layout()
    if path is not None:
        save_png(fig, path, dpi=120)
    return fig
