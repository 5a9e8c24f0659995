"""Where a policy acts: the statistics a curve logs at each evaluation (issue 41).

SAC in an offline LASER space starts near the expert's conditional mean (the untrained actor's
deterministic action is the latent box's centre) and can drift to the box's outer region, which
decodes to actions unlike any expert's. These statistics show that drift on every curve, computed
over the DETERMINISTIC actions of the evaluation episodes (``agents.evaluate``): the policy whose
return the same curve row reports, on the same episode seeds at every evaluation. With
z (N, k) the latent actions, a (N, d_a) the actions the task env got (decoded and clipped in a
LASER space, the policy's own in the original and OSC spaces):

    eval_latent_edge_frac   share of latent entries z_ij with |z_ij - c_j| > LATENT_EDGE * h_j,
                            c, h the centre and half-width of the latent box (NaN in original space)
    eval_latent_absz        mean over entries of |z_ij - m_j| / s_j, m and s the per-dim mean and
                            std of the encoder's means on the data the box was fitted on
                            (``Laser.fit_latent_box``): how far, in the data's own spread, the
                            policy acts from where the expert data encodes (NaN in original space,
                            and for a LASER saved before these were stored)
    eval_action_edge_frac   share of action entries within ACTION_EDGE_TOL of the action box's
                            edge: |a_ij - c_j| >= (1 - ACTION_EDGE_TOL) * h_j
    ent_coef                SAC's entropy coefficient at the evaluation (exp(log_ent_coef) when
                            tuned, the fixed value otherwise)

All arrays are float; boxes are (low, high) pairs of (d,) arrays broadcast over rows.
"""

from __future__ import annotations

from typing import Any

import numpy as np

# The curve columns, in order (agents.CURVE_COLUMNS holds them as one block).
EVAL_ACTION_COLUMNS = ("eval_latent_edge_frac", "eval_latent_absz", "eval_action_edge_frac", "ent_coef")
LATENT_EDGE = 0.9  # a latent entry beyond 0.9 of the box's half-width from its centre is "outer"
# an action entry within 1% of the box's half-width from its edge is "at the edge" (the same
# tolerance as the online LASER's laser_edge_frac over its update batches, laser_lib/online.py)
ACTION_EDGE_TOL = 0.01


def _relative_offset(x: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """|x - c| / h per entry, (N, d), for the box [low, high] of centre c and half-width h."""
    x, low, high = (np.asarray(v, dtype=np.float64) for v in (x, low, high))
    if x.ndim != 2 or x.shape[1] != low.shape[-1] or low.shape != high.shape:
        raise ValueError(f"expected rows (N, d) and a box of (d,) bounds, got {x.shape}, {low.shape}, {high.shape}")
    if not (high > low).all():
        raise ValueError(f"box needs low < high, got {low} and {high}")
    return np.abs(x - (high + low) / 2) / ((high - low) / 2)


def latent_edge_frac(z: np.ndarray, low: np.ndarray, high: np.ndarray, edge: float = LATENT_EDGE) -> float:
    """Share of latent entries (N, k) farther than ``edge`` of the half-width from the box's centre."""
    return float((_relative_offset(z, low, high) > edge).mean())


def action_edge_frac(a: np.ndarray, low: np.ndarray, high: np.ndarray, tol: float = ACTION_EDGE_TOL) -> float:
    """Share of action entries (N, d_a) within ``tol`` of the half-width from the box's edge."""
    return float((_relative_offset(a, low, high) >= 1.0 - tol).mean())


def latent_absz(z: np.ndarray, mean: np.ndarray, std: np.ndarray) -> float:
    """Mean over entries of |z_ij - mean_j| / std_j for latent rows z (N, k); NaN if a std is NaN."""
    z, mean, std = (np.asarray(v, dtype=np.float64) for v in (z, mean, std))
    if z.ndim != 2 or z.shape[1] != mean.shape[-1] or mean.shape != std.shape:
        raise ValueError(f"expected rows (N, k) and (k,) mean and std, got {z.shape}, {mean.shape}, {std.shape}")
    if not (np.isnan(std) | (std > 0)).all():
        raise ValueError(f"std must be > 0 (or NaN: unknown), got {std}")
    return float((np.abs(z - mean) / std).mean())


def ent_coef(model: Any) -> float:
    """SAC's entropy coefficient now: exp(log_ent_coef) when tuned ("auto"), else the fixed one."""
    if getattr(model, "ent_coef_optimizer", None) is not None and getattr(model, "log_ent_coef", None) is not None:
        return float(model.log_ent_coef.detach().exp().item())
    return float(model.ent_coef_tensor.item())


def eval_action_stats(action: np.ndarray, action_box: tuple[np.ndarray, np.ndarray],
                      latent: np.ndarray | None = None, laser: Any = None) -> dict[str, float]:
    """The EVAL_ACTION_COLUMNS but ent_coef for one evaluation's actions (module docstring).

    ``action`` (N, d_a): what the task env got; ``action_box``: its (low, high). ``latent``
    (N, k) and ``laser`` (the ``laser.Laser`` whose box and encoder-mean stats the latent is
    read against) in a LASER space; both None in the original and OSC spaces (latent columns NaN).
    """
    out = {"eval_latent_edge_frac": float("nan"), "eval_latent_absz": float("nan"),
           "eval_action_edge_frac": action_edge_frac(action, *action_box)}
    if latent is not None:
        out["eval_latent_edge_frac"] = latent_edge_frac(latent, *laser.latent_box())
        out["eval_latent_absz"] = latent_absz(latent, *laser.latent_mu_stats())
    return out
