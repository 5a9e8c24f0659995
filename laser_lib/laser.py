"""LASER: a robot-state-conditioned action autoencoder with latent dynamics (paper Sec. IV).

Networks (paper Sec. IV-A), with s_r the robot state, a the original action, z the latent action:
    encoder     E(a, s_r) -> N(mu, sigma)      mu, sigma: (N, latent_dim)
    decoder     D(s_r, z) -> a_hat             (N, d_a)
    transition  T(s_r, z) -> s_r'_hat          (N, d_r)
Loss (Eqs. 1-4), z = mu + sigma * eps (variational) or z = mu (autoencoder):
    L = b_rec * ||a - D(s_r, z)||^2 + b_dyn * ||s_r' - T(s_r, z)||^2
        + b_KL * KL(N(mu, sigma) || N(0, 1))
Squared errors are summed over dimensions and averaged over the batch; the KL is summed over
latent dimensions and averaged over the batch. All three are computed in NORMALISED units: a,
s_r and s_r' are standardised with mean/std fitted on the training split (s_r' uses the s_r
normaliser, both being robot states). T predicts s_r' as s_r + delta in normalised units, so the
network learns the change while the loss stays the paper's error on s_r' itself.
Equation numbers follow the paper: (1) L_rec, (2) L_dyn, (3) L_KL, (4) the weighted sum.

Bounded decoder (``LaserConfig.decoder_output = "tanh"``, the default; ours, the paper gives no
output layer): D's last layer is squashed IN ACTION UNITS, a_hat = c + h * tanh(D_raw(s_r, z))
with c, h the centre and half-width of the action box [action_low, action_high] (the env's Box,
[-1, 1] for every task here), so no latent z and no weights can decode outside the box. The
squash is applied before standardising: a tanh on standardised units would bound a_hat to
c_n +- h_n of the normalised box only if those were its bounds, and they move with the fitted
mean/std. Eq. 1 is still the standardised error ((a - a_hat) / std)^2, so its numbers read as
before; the action normaliser now only weights the dims of Eq. 1 and no longer changes what D
outputs. ``"linear"`` is the unbounded standardised output of format-1 checkpoints (which load
with it). See docs/laser_variants.md, "Bounded decoder".

Variants (Sec. V-A "Ablations"; REFERENCE.md gives the reading of the paper's typo):
    name   conditioned  dynamics  variational   b_rec  b_dyn  b_KL
    CDVAE  yes          yes       yes           1      1      0.01   (= LASER)
    CDAE   yes          yes       no            1      1      0
    CVAE   yes          no        yes           1      0      0.01
    CAE    yes          no        no            1      0      0
    DVAE   no           yes       yes           1      1      0.01
    DAE    no           yes       no            1      1      0
    VAE    no           no        yes           1      0      0.01
    AE     no           no        no            1      0      0
"C": encoder E(a, s_r) and decoder D(s_r, z) see s_r; without it E(a) and D(z). T(s_r, z) always
sees s_r since it predicts s_r'. Without "D" the transition exists, its loss is logged, weight 0.
Autoencoders ("AE") are deterministic: ``encode`` reports sigma = 0 (a point mass).

Public arrays are float32 numpy in the environment's units; single rows (d,) or batches (N, d).
"""

from __future__ import annotations

import dataclasses
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pandas as pd
import torch
from torch import nn
from tqdm import tqdm

from laser_lib.data import TransitionDataset

FORMAT = "laser-model/2"  # /2 adds the action box buffers and the bounded decoder (decoder_output)
LEGACY_FORMATS = ("laser-model/1",)  # loaded with decoder_output="linear": their own numbers
DECODER_OUTPUTS = ("tanh", "linear")
_CKPT_KEYS = ("config", "action_dim", "robot_state_dim", "task", "state_dict")
LOG_STD_RANGE = (-10.0, 2.0)  # clamp of the encoder's log sigma, keeps exp() finite
# Normaliser std floor: near-constant dims (e.g. a quaternion component) would otherwise turn
# numerical noise into large normalised errors that dominate L_dyn.
STD_FLOOR = 1e-3
ACTIVE_FRACTION = 0.05  # latent_activity: a dim is active if its score >= 5% of the largest
PRIOR_BOX = 3.0  # latent action box of an unfitted model: +-3 sigma of the N(0, 1) prior
BOX_MARGIN = 0.1  # fitted latent box: quantile range widened by 10% of its width on each side
BOX_MIN_HALF_WIDTH = 1e-2  # so a collapsed (inactive) dim still gives a non-degenerate Box
LATENT_STAT_BUFFERS = ("latent_mu_mean", "latent_mu_std")  # fit_latent_box's encoder-mean stats


@dataclass(frozen=True)
class VariantSpec:
    """Which parts of LASER a variant uses (see the module table)."""

    conditioned: bool  # "C": encoder and decoder conditioned on s_r
    dynamics: bool  # "D": dynamics loss on (b_dyn = 1) or off (0)
    variational: bool  # "VAE": sampled z and KL loss (b_KL = 0.01); "AE": z = mu, b_KL = 0

    @property
    def default_betas(self) -> tuple[float, float, float]:
        """(b_rec, b_dyn, b_KL) of the paper, Sec. V-A."""
        return 1.0, float(self.dynamics), 0.01 if self.variational else 0.0


VARIANTS: dict[str, VariantSpec] = {
    "CDVAE": VariantSpec(True, True, True), "CDAE": VariantSpec(True, True, False),
    "CVAE": VariantSpec(True, False, True), "CAE": VariantSpec(True, False, False),
    "DVAE": VariantSpec(False, True, True), "DAE": VariantSpec(False, True, False),
    "VAE": VariantSpec(False, False, True), "AE": VariantSpec(False, False, False),
}


@dataclass
class LaserConfig:
    """Training setup of one LASER model. Sizes, lr and epochs are NOT given in the paper."""

    variant: str = "CDVAE"  # key of VARIANTS; CDVAE is LASER (Sec. V-A)
    latent_dim: int = 4  # paper: 4 on Wipe (Exp4a); not stated for Door, our choice there
    hidden_sizes: tuple[int, ...] = (256, 256)  # ReLU MLP widths of E, D, T; our choice
    learning_rate: float = 1e-3  # Adam step size; our choice
    epochs: int = 50  # passes over the training split; our choice
    batch_size: int = 256  # rows per gradient step; our choice
    beta_rec: float | None = None  # None = variant default (1, Sec. V-A); a value overrides
    beta_dyn: float | None = None  # None = 1 with "D", 0 without
    beta_kl: float | None = None  # None = 0.01 for VAE variants, 0 for AE
    val_fraction: float = 0.1  # held-out share (whole episodes when known); our choice
    seed: int = 0  # seeds weight init, the split, shuffling and the latent noise
    weight_decay: float = 0.0  # Adam L2 penalty; the paper uses none that it reports
    progress: bool = True  # tqdm bar over epochs in fit()
    # The agent's latent action box (LatentActionWrapper) spans these quantiles of the encoded
    # training actions' mu, per dim (plus BOX_MARGIN): the policy explores where the data lives,
    # for variational and plain autoencoders alike (AEs have no prior to take a box from). Ours.
    latent_box_quantile: float = 0.005
    # D's output layer: "tanh" bounds a_hat to the action box in action units (module docstring);
    # "linear" is the unbounded standardised output of format-1 checkpoints. Ours.
    decoder_output: str = "tanh"

    def __post_init__(self) -> None:
        if self.variant not in VARIANTS:
            raise ValueError(f"unknown variant {self.variant!r}; valid: {list(VARIANTS)}")
        if self.decoder_output not in DECODER_OUTPUTS:
            raise ValueError(f"decoder_output must be one of {DECODER_OUTPUTS}, got {self.decoder_output!r}")
        self.hidden_sizes = tuple(int(h) for h in self.hidden_sizes)
        for name in ("latent_dim", "epochs", "batch_size"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if not self.hidden_sizes or min(self.hidden_sizes) < 1:
            raise ValueError(f"hidden_sizes must be positive widths, got {self.hidden_sizes}")
        if not self.learning_rate > 0:
            raise ValueError(f"learning_rate must be > 0, got {self.learning_rate}")
        if not 0.0 <= self.latent_box_quantile < 0.5:
            raise ValueError(f"latent_box_quantile must be in [0, 0.5), got {self.latent_box_quantile}")
        if not 0.0 <= self.val_fraction < 1.0:
            raise ValueError(f"val_fraction must be in [0, 1), got {self.val_fraction}")
        for name in ("beta_rec", "beta_dyn", "beta_kl", "weight_decay"):
            value = getattr(self, name)
            if value is not None and not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite value >= 0, got {value}")

    @property
    def betas(self) -> tuple[float, float, float]:
        """Resolved (b_rec, b_dyn, b_KL): explicit values, else the variant's defaults."""
        defaults = VARIANTS[self.variant].default_betas
        given = (self.beta_rec, self.beta_dyn, self.beta_kl)
        return tuple(float(d if g is None else g) for g, d in zip(given, defaults))

    def to_dict(self) -> dict[str, Any]:
        """Plain dict of primitives (tuples as lists) for torch.load(weights_only=True)."""
        out = dataclasses.asdict(self)
        out["hidden_sizes"] = list(self.hidden_sizes)
        return out


def _mlp(n_in: int, hidden: tuple[int, ...], n_out: int) -> nn.Sequential:
    layers: list[nn.Module] = []
    for width in hidden:
        layers += [nn.Linear(n_in, width), nn.ReLU()]
        n_in = width
    return nn.Sequential(*layers, nn.Linear(n_in, n_out))


def _reexpress_inputs(layer: nn.Linear, blocks: list[tuple[tuple[torch.Tensor, torch.Tensor], ...]]) -> None:
    """Re-express the first columns of ``layer`` (one block per normalised input, in order:
    ((old_mean, old_std), (new_mean, new_std))) in the new units; see Laser.refit_normalisers."""
    start = 0
    for (m_old, s_old), (m_new, s_new) in blocks:
        cols = slice(start, start + len(m_old))
        w = layer.weight[:, cols]
        layer.bias.add_(w @ ((m_new - m_old) / s_old))
        layer.weight[:, cols] = w * (s_new / s_old)
        start += len(m_old)


def _rescale_output(layer: nn.Linear, scale: torch.Tensor, shift: torch.Tensor | None) -> None:
    """Output row i of ``layer`` -> scale_i * row_i (+ shift_i on the bias)."""
    layer.weight.mul_(scale[:, None])
    layer.bias.mul_(scale)
    if shift is not None:
        layer.bias.add_(shift)


def _rows(x: Any, dim: int, name: str) -> tuple[np.ndarray, bool]:
    """(x as float32 (N, dim), was_single_row); ValueError naming expected vs got shape."""
    arr = np.asarray(x, dtype=np.float32)
    if arr.ndim not in (1, 2) or arr.shape[-1] != dim:
        raise ValueError(f"{name}: expected shape (N, {dim}) or ({dim},), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name}: contains NaN/inf")
    return (arr[None] if arr.ndim == 1 else arr), arr.ndim == 1


def _box(low: Any, high: Any, dim: int) -> tuple[torch.Tensor, torch.Tensor]:
    """The action box as two float32 (dim,) tensors; ValueError unless finite with low < high."""
    lo, hi = (np.array(np.broadcast_to(np.asarray(x, np.float64), (dim,))) for x in (low, high))
    if not (np.isfinite(lo).all() and np.isfinite(hi).all() and (lo < hi).all()):
        raise ValueError(f"action box needs finite action_low < action_high, got {lo} and {hi}")
    return torch.as_tensor(lo, dtype=torch.float32), torch.as_tensor(hi, dtype=torch.float32)


class Laser(nn.Module):
    """Encoder, decoder and latent transition of one LASER variant, with its normalisers.

    ``action_low`` / ``action_high`` (scalars or (d_a,)): the env's action box, which the
    "tanh" decoder cannot leave; [-1, 1], the Box of every task here, by default.
    """

    def __init__(self, config: LaserConfig, action_dim: int, robot_state_dim: int,
                 task: str | None = None, action_low: Any = -1.0, action_high: Any = 1.0) -> None:
        super().__init__()
        if action_dim < 1 or robot_state_dim < 1:
            raise ValueError(f"dims must be >= 1, got action_dim={action_dim}, "
                             f"robot_state_dim={robot_state_dim}")
        box_low, box_high = _box(action_low, action_high, int(action_dim))
        self.config, self.variant = config, VARIANTS[config.variant]
        self.action_dim, self.robot_state_dim = int(action_dim), int(robot_state_dim)
        self.latent_dim, self.task = int(config.latent_dim), task
        cond = self.robot_state_dim if self.variant.conditioned else 0
        with torch.random.fork_rng(devices=[]):  # seeded init without touching global RNG
            torch.manual_seed(config.seed)
            self.encoder = _mlp(self.action_dim + cond, config.hidden_sizes, 2 * self.latent_dim)
            self.decoder = _mlp(cond + self.latent_dim, config.hidden_sizes, self.action_dim)
            self.transition = _mlp(self.robot_state_dim + self.latent_dim, config.hidden_sizes,
                                   self.robot_state_dim)
        # Normalisers (identity until fit_normalisers); buffers, so saved in the state_dict.
        for name, dim in (("action", self.action_dim), ("state", self.robot_state_dim)):
            self.register_buffer(f"{name}_mean", torch.zeros(dim))
            self.register_buffer(f"{name}_std", torch.ones(dim))
        self.register_buffer("normalisers_fitted", torch.tensor(False))
        self.register_buffer("action_low", box_low)
        self.register_buffer("action_high", box_high)
        self.register_buffer("latent_low", torch.full((self.latent_dim,), -PRIOR_BOX))
        self.register_buffer("latent_high", torch.full((self.latent_dim,), PRIOR_BOX))
        # Per-dim mean and std of the encoder's means on the data the box is fitted on
        # (fit_latent_box): where, and how spread, the data lives in the latent space. The curves
        # read the policy's latent actions against them (laser_lib/policy_stats.py). N(0, 1)'s
        # until fitted, as the prior box; NaN (unknown) in checkpoints saved before they existed.
        for name, fill in zip(LATENT_STAT_BUFFERS, (0.0, 1.0)):
            self.register_buffer(name, torch.full((self.latent_dim,), fill))

    def _load_from_state_dict(self, state_dict: dict[str, Any], prefix: str, *args: Any) -> None:
        """torch's loading hook (also under an SB3 policy): a state saved before the encoder-mean
        stats existed loads them as NaN, unknown, instead of failing on the missing keys."""
        for name in LATENT_STAT_BUFFERS:
            if prefix + name not in state_dict:
                state_dict[prefix + name] = torch.full((self.latent_dim,), float("nan"))
        super()._load_from_state_dict(state_dict, prefix, *args)

    # ------------------------------------------------------------------ torch core
    def _device(self) -> torch.device:
        return self.action_mean.device

    def _norm_a(self, a: torch.Tensor) -> torch.Tensor:
        return (a - self.action_mean) / self.action_std

    def _norm_s(self, s: torch.Tensor) -> torch.Tensor:
        return (s - self.state_mean) / self.state_std

    def _encode_n(self, a_n: torch.Tensor, s_n: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Normalised a, s_r -> (mu, log_sigma); log_sigma is meaningless for AE variants."""
        x = torch.cat([a_n, s_n], -1) if self.variant.conditioned else a_n
        mu, log_std = self.encoder(x).chunk(2, dim=-1)
        return mu, log_std.clamp(*LOG_STD_RANGE)

    def _decode_raw(self, s_n: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        """Normalised s_r, latent z -> D's last layer before the output map of ``_decode_a``."""
        return self.decoder(torch.cat([s_n, z], -1) if self.variant.conditioned else z)

    def _decode_a(self, s_n: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        """Normalised s_r, latent z -> a_hat in ORIGINAL action units; inside the action box for
        decoder_output="tanh" (squashed in action units, see the module docstring)."""
        raw = self._decode_raw(s_n, z)
        if self.config.decoder_output == "linear":
            return raw * self.action_std + self.action_mean
        centre, half = (self.action_high + self.action_low) / 2, (self.action_high - self.action_low) / 2
        return centre + half * torch.tanh(raw)

    def _transition_n(self, s_n: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        """Normalised s_r, z -> normalised s_r' predicted as s_r + delta."""
        return s_n + self.transition(torch.cat([s_n, z], -1))

    def decode_torch(self, robot_state_t: torch.Tensor, z_t: torch.Tensor) -> torch.Tensor:
        """Differentiable D(s_r, z) in ORIGINAL action units; (N, d_r), (N, k) -> (N, d_a).

        Gradients flow to the decoder's parameters and to z_t (online LASER, Sec. IV-C).
        For unconditioned variants robot_state_t is ignored (it may be None).
        """
        s_n = self._norm_s(robot_state_t) if self.variant.conditioned else None
        return self._decode_a(s_n, z_t)

    def loss_terms(self, s: torch.Tensor, a: torch.Tensor, s_next: torch.Tensor,
                   generator: torch.Generator | None = None) -> dict[str, torch.Tensor]:
        """Eq. 4 and its terms for a batch: {"loss", "rec", "dyn", "kl"}, scalar tensors, and
        "kl_dims" (k,), the batch-mean KL of each latent dim (it sums to "kl").

        s (B, d_r), a (B, d_a), s_next (B, d_r) in original units; the terms are computed in
        normalised units, summed over dims and averaged over the batch. ``generator`` draws the
        latent noise eps (VAE variants only).
        """
        s_n, a_n, sn_n = self._norm_s(s), self._norm_a(a), self._norm_s(s_next)
        mu, log_std = self._encode_n(a_n, s_n)
        if self.variant.variational:  # reparameterisation trick (Kingma & Welling)
            eps = torch.randn(mu.shape, generator=generator).to(mu.device)
            z = mu + log_std.exp() * eps
            kl_dims = 0.5 * (mu.pow(2) + (2 * log_std).exp() - 1 - 2 * log_std).mean(0)  # Eq. 3
        else:
            z, kl_dims = mu, torch.zeros(self.latent_dim, device=mu.device)
        kl = kl_dims.sum()
        # Eq. 1 on the standardised error of a_hat decoded in action units (bounded decoder).
        rec = ((a - self._decode_a(s_n, z)) / self.action_std).pow(2).sum(-1).mean()
        dyn = (sn_n - self._transition_n(s_n, z)).pow(2).sum(-1).mean()  # Eq. 2
        b_rec, b_dyn, b_kl = self.config.betas
        return {"loss": b_rec * rec + b_dyn * dyn + b_kl * kl, "rec": rec, "dyn": dyn, "kl": kl,
                "kl_dims": kl_dims}

    # ------------------------------------------------------------------ training
    def _as_dataset(self, dataset: TransitionDataset | Mapping[str, Any]) -> TransitionDataset:
        if not isinstance(dataset, TransitionDataset):
            dataset = TransitionDataset.from_dict(dataset)
        dataset.validate()  # re-check in case arrays were modified in place (NaN/inf, shapes)
        for name, want, got in (("action_dim", self.action_dim, dataset.action_dim),
                                ("robot_state_dim", self.robot_state_dim, dataset.robot_state_dim)):
            if want != got:
                raise ValueError(f"{name} mismatch: model expects {want}, data has {got}")
        return dataset

    def _adopt_task(self, dataset: TransitionDataset) -> None:
        data_task = dataset.metadata.get("task")
        if data_task is not None and self.task is not None and data_task != self.task:
            raise ValueError(f"task mismatch: model is for {self.task!r}, data is {data_task!r}")
        self.task = self.task if data_task is None else data_task

    def _tensors(self, ds: TransitionDataset) -> tuple[torch.Tensor, ...]:
        dev = self._device()
        return tuple(torch.as_tensor(x, device=dev)
                     for x in (ds.robot_state, ds.action, ds.next_robot_state))

    def fit_normalisers(self, dataset: TransitionDataset | Mapping[str, Any], action_std_floor: float = 0.0) -> None:
        """Set the a / s_r mean and std (floored at STD_FLOOR) from the given data.

        ``action_std_floor`` (a fraction of the action box's half-width, 0 <= f < 1) floors each
        action entry's std at f x its half-width as well: Eq. 1 weighs an entry by 1/std^2, so f
        caps that weight at 1/f^2 for an entry the data holds near one value (the online LASER's
        refits, ``online.OnlineConfig.action_std_floor``; issue 38). 0: STD_FLOOR alone, as before.
        """
        if not 0.0 <= action_std_floor < 1.0:
            raise ValueError(f"action_std_floor must be in [0, 1), got {action_std_floor}")
        ds = self._as_dataset(dataset)
        half = ((self.action_high - self.action_low) / 2).double().cpu().numpy()
        for name, x in (("action", ds.action), ("state", ds.robot_state)):
            x64 = x.astype(np.float64)
            floor = np.maximum(STD_FLOOR, action_std_floor * half) if name == "action" and action_std_floor else STD_FLOOR
            getattr(self, f"{name}_mean").copy_(torch.as_tensor(x64.mean(0)))
            getattr(self, f"{name}_std").copy_(torch.as_tensor(np.maximum(x64.std(0), floor)))
        self.normalisers_fitted.fill_(True)

    @torch.no_grad()
    def refit_normalisers(self, dataset: TransitionDataset | Mapping[str, Any], action_std_floor: float = 0.0) -> None:
        """Refresh the a / s_r normalisers from new data WITHOUT changing what the model computes.

        The new mean/std (as ``fit_normalisers``) replace the old ones and the layers that read or
        write normalised units are re-expressed in the new units: for x_n = (x - m) / s, a first
        layer W x_n + b equals W' x_n' + b' with W' = W s' / s (per input column) and
        b' = b + W (m' - m) / s; T's output delta (normalised s_r) is scaled by s / s'; the
        "linear" decoder's output row by s_a / s_a', shifted by (m_a - m_a') / s_a'. E, D and T
        therefore give the same mu, sigma, a_hat and s_r'_hat as before (up to float rounding):
        the latent space and its box stay where they were, while Eq. 1-2 weigh dims by the new
        data's spread (the online LASER refreshes them on a schedule, laser_lib/online.py).
        """
        if not bool(self.normalisers_fitted):
            return self.fit_normalisers(dataset, action_std_floor)
        old = {n: (getattr(self, f"{n}_mean").clone(), getattr(self, f"{n}_std").clone())
               for n in ("action", "state")}
        self.fit_normalisers(dataset, action_std_floor)
        new = {n: (getattr(self, f"{n}_mean"), getattr(self, f"{n}_std")) for n in ("action", "state")}
        cond = self.variant.conditioned
        enc_in = ["action"] + (["state"] if cond else [])
        _reexpress_inputs(self.encoder[0], [(old[n], new[n]) for n in enc_in])
        if cond:
            _reexpress_inputs(self.decoder[0], [(old["state"], new["state"])])
        _reexpress_inputs(self.transition[0], [(old["state"], new["state"])])
        _rescale_output(self.transition[-1], old["state"][1] / new["state"][1], None)
        if self.config.decoder_output == "linear":
            (m_a, s_a), (m_new, s_new) = old["action"], new["action"]
            _rescale_output(self.decoder[-1], s_a / s_new, (m_a - m_new) / s_new)

    def fit(self, dataset: TransitionDataset | Mapping[str, Any]) -> pd.DataFrame:
        """Train on (s_r, a, s_r') with Adam; return the history, one row per epoch and split.

        Columns: epoch (1-based), split ("train"/"val"), loss, rec, dyn, kl (train: mean over
        the epoch's batches; val: after the epoch, one noise sample) and r2 (reconstruction
        R^2 from z = mu after the epoch, original units). Normalisers are fitted on the training
        split at the first fit only, so a second fit continues training the same space.
        """
        ds = self._as_dataset(dataset)
        self._adopt_task(ds)
        cfg = self.config
        train, val = ds.split(cfg.val_fraction, cfg.seed)
        if len(train) == 0:
            raise ValueError("no training rows")
        self.check_actions_in_box(ds.action)
        if not bool(self.normalisers_fitted):
            self.fit_normalisers(train)
        gen = torch.Generator().manual_seed(cfg.seed)
        opt = torch.optim.Adam(self.parameters(), lr=cfg.learning_rate,
                               weight_decay=cfg.weight_decay)
        data_t, rows = self._tensors(train), []
        bar = tqdm(range(1, cfg.epochs + 1), disable=not cfg.progress, desc=f"LASER {cfg.variant}")
        for epoch in bar:
            self.train()
            sums, n_seen = dict.fromkeys(("loss", "rec", "dyn", "kl"), 0.0), 0
            for idx in torch.randperm(len(train), generator=gen).split(cfg.batch_size):
                terms = self.loss_terms(*(x[idx.to(x.device)] for x in data_t), generator=gen)
                self._check_finite(terms, epoch)
                opt.zero_grad()
                terms["loss"].backward()
                opt.step()
                for k in sums:
                    sums[k] += terms[k].item() * len(idx)
                n_seen += len(idx)
            means = {k: v / n_seen for k, v in sums.items()}
            rows.append({"epoch": epoch, "split": "train", **means,
                         "r2": self.reconstruction_r2(train)})
            if len(val):
                rows.append({"epoch": epoch, "split": "val", **self._evaluate(val, gen, epoch)})
            bar.set_postfix(loss=f"{rows[-1]['loss']:.4f}", rec=f"{rows[-1]['rec']:.4f}")
        self.eval()
        self.fit_latent_box(train)
        return pd.DataFrame(rows, columns=["epoch", "split", "loss", "rec", "dyn", "kl", "r2"])

    def check_actions_in_box(self, action: np.ndarray) -> None:
        """ValueError if a "tanh" decoder is asked to learn actions (N, d_a) it cannot output."""
        if self.config.decoder_output != "tanh":
            return
        lo, hi = (b.cpu().numpy() for b in (self.action_low, self.action_high))
        out = np.nonzero(((action < lo) | (action > hi)).any(axis=1))[0]
        if len(out):
            raise ValueError(f"action: {len(out)} rows outside the action box [{lo}, {hi}] of the "
                             f"bounded decoder, first row {int(out[0])}: {action[out[0]]}")

    def fit_latent_box(self, dataset: TransitionDataset | Mapping[str, Any]) -> None:
        """Set the latent action box from the encoded data: per dim, the [q, 1-q] quantiles of mu
        (q = config.latent_box_quantile) widened by BOX_MARGIN of the width on each side; and the
        per-dim mean and std of mu (the std floored at STD_FLOOR: a collapsed dim), kept with it."""
        ds = self._as_dataset(dataset)
        mu, _ = self.encode(ds.action, ds.robot_state)
        mu = mu.astype(np.float64)
        q = self.config.latent_box_quantile
        lo, hi = np.quantile(mu, [q, 1.0 - q], axis=0)
        centre, half = (lo + hi) / 2, np.maximum((hi - lo) * (0.5 + BOX_MARGIN), BOX_MIN_HALF_WIDTH)
        self.latent_low.copy_(torch.as_tensor(centre - half))
        self.latent_high.copy_(torch.as_tensor(centre + half))
        self.latent_mu_mean.copy_(torch.as_tensor(mu.mean(0)))
        self.latent_mu_std.copy_(torch.as_tensor(np.maximum(mu.std(0), STD_FLOOR)))

    def latent_box(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high), each (latent_dim,) float32: the latent action space an agent acts in.
        +-PRIOR_BOX until ``fit`` (or ``fit_latent_box``) has seen data."""
        return (self.latent_low.cpu().numpy().astype(np.float32),
                self.latent_high.cpu().numpy().astype(np.float32))

    def set_latent_box_sds(self, sds: float) -> None:
        """Replace the latent box by the encoder means' mean +- ``sds`` of their stds per dim (the
        stats ``fit_latent_box`` keeps; half-widths floored at BOX_MIN_HALF_WIDTH), e.g. 2 or 1.5
        instead of the quantile box's ~3.3 (issue 41). ValueError for a LASER without the stats."""
        if not (np.isfinite(sds) and sds > 0):
            raise ValueError(f"sds must be finite and > 0, got {sds}")
        mean, std = self.latent_mu_stats()
        if not np.isfinite(std).all():
            raise ValueError("this LASER stores no encoder-mean stats (saved before they were kept): "
                             "fit it again for a box in encoder-mean stds")
        half = np.maximum(sds * std, BOX_MIN_HALF_WIDTH)
        self.latent_low.copy_(torch.as_tensor(mean - half))
        self.latent_high.copy_(torch.as_tensor(mean + half))

    def latent_mu_stats(self) -> tuple[np.ndarray, np.ndarray]:
        """(mean, std), each (latent_dim,) float64: the encoder means' per-dim mean and std on the
        box's fit data (``fit_latent_box``); 0 and 1 (the prior) before it, NaN if not stored."""
        return tuple(getattr(self, n).cpu().numpy().astype(np.float64) for n in LATENT_STAT_BUFFERS)

    @staticmethod
    def _check_finite(terms: dict[str, torch.Tensor], epoch: int) -> None:
        for name in ("rec", "dyn", "kl", "loss"):  # name the term first, the sum last
            if not torch.isfinite(value := terms[name]):
                raise FloatingPointError(
                    f"non-finite {name} loss ({value.item()}) at epoch {epoch}")

    @torch.no_grad()
    def _evaluate(self, ds: TransitionDataset, gen: torch.Generator,
                  epoch: int) -> dict[str, float]:
        self.eval()
        terms = self.loss_terms(*self._tensors(ds), generator=gen)
        self._check_finite(terms, epoch)
        scalars = {k: terms[k].item() for k in ("loss", "rec", "dyn", "kl")}
        return {**scalars, "r2": self.reconstruction_r2(ds)}

    # ------------------------------------------------------------------ numpy API
    def _to_t(self, x: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(x, device=self._device())

    def _state_rows(self, robot_state: Any, n: int) -> np.ndarray | None:
        """Check s_r against d_r and the batch size n; None allowed for unconditioned variants."""
        if robot_state is None and not self.variant.conditioned:
            return None
        s, _ = _rows(robot_state, self.robot_state_dim, "robot_state")
        if len(s) != n:
            raise ValueError(f"robot_state: {len(s)} rows, expected {n} to match the other input")
        return s

    @torch.no_grad()
    def encode(self, action: Any, robot_state: Any) -> tuple[np.ndarray, np.ndarray]:
        """E(a, s_r) -> (mu, sigma), each (N, k) for (N, d) inputs or (k,) for single rows.

        sigma is 0 for autoencoder variants (deterministic z = mu).
        """
        a, single = _rows(action, self.action_dim, "action")
        s = self._state_rows(robot_state, len(a))
        s_n = self._norm_s(self._to_t(s)) if s is not None else None
        mu, log_std = self._encode_n(self._norm_a(self._to_t(a)), s_n)
        std = log_std.exp() if self.variant.variational else torch.zeros_like(mu)
        out = [t.cpu().numpy().astype(np.float32) for t in (mu, std)]
        return (out[0][0], out[1][0]) if single else (out[0], out[1])

    def _latent_rows(self, z: Any) -> tuple[np.ndarray, bool]:
        return _rows(z, self.latent_dim, "z")

    @torch.no_grad()
    def decode(self, robot_state: Any, z: Any) -> np.ndarray:
        """D(s_r, z) -> a_hat in ORIGINAL action units, (N, d_a) or (d_a,) for a single row."""
        z_arr, single = self._latent_rows(z)
        s = self._state_rows(robot_state, len(z_arr))
        a = self.decode_torch(self._to_t(s) if s is not None else None, self._to_t(z_arr))
        a = a.cpu().numpy().astype(np.float32)
        return a[0] if single else a

    @torch.no_grad()
    def predict_next_robot_state(self, robot_state: Any, z: Any) -> np.ndarray:
        """T(s_r, z) -> s_r'_hat in original units, (N, d_r) or (d_r,) for a single row."""
        z_arr, single = self._latent_rows(z)
        if robot_state is None:
            raise ValueError("robot_state is required: T(s_r, z) is always conditioned on s_r")
        s = self._state_rows(robot_state, len(z_arr))
        s_next_n = self._transition_n(self._norm_s(self._to_t(s)), self._to_t(z_arr))
        out = (s_next_n * self.state_std + self.state_mean).cpu().numpy().astype(np.float32)
        return out[0] if single else out

    # ------------------------------------------------------------------ analysis
    def reconstruction_r2(self, dataset: TransitionDataset | Mapping[str, Any]) -> float:
        """1 - SSE/SST of decode(s_r, mu) vs a, pooled over all action dims (original units)."""
        ds = self._as_dataset(dataset) if not isinstance(dataset, TransitionDataset) else dataset
        mu, _ = self.encode(ds.action, ds.robot_state)
        err = ds.action.astype(np.float64) - self.decode(ds.robot_state, mu)
        sst = ((ds.action - ds.action.mean(0)) ** 2).sum(dtype=np.float64)
        return float(1.0 - (err ** 2).sum() / max(sst, 1e-12))

    def latent_activity(self, dataset: TransitionDataset | Mapping[str, Any]) -> pd.DataFrame:
        """Per latent dim: mean_kl, mu_var, mu_mean, active (the quantity of Fig. 6).

        mean_kl: mean over the data of KL(N(mu_j, sigma_j) || N(0, 1)) (NaN for AE variants,
        where z is a point mass). Rule: a dim is active if its score >= ACTIVE_FRACTION (5%)
        of the largest score, the score being mean_kl (VAE) or mu_var (AE).
        """
        ds = self._as_dataset(dataset)
        mu, std = (x.astype(np.float64) for x in self.encode(ds.action, ds.robot_state))
        if self.variant.variational:
            kl = (0.5 * (mu ** 2 + std ** 2 - 1.0) - np.log(std)).mean(0)
        else:
            kl = np.full(self.latent_dim, np.nan)
        score = kl if self.variant.variational else mu.var(0)
        active = score >= ACTIVE_FRACTION * score.max()
        return pd.DataFrame({"dim": np.arange(self.latent_dim), "mean_kl": kl,
                             "mu_var": mu.var(0), "mu_mean": mu.mean(0), "active": active})

    # ------------------------------------------------------------------ files
    def save(self, path: str | Path) -> Path:
        """Write ONE torch file: a dict of primitives and tensors (normalisers in state_dict)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        weights = {k: v.detach().cpu() for k, v in self.state_dict().items()}
        torch.save({"format": FORMAT, "config": self.config.to_dict(),
                    "action_dim": self.action_dim, "robot_state_dim": self.robot_state_dim,
                    "task": self.task, "state_dict": weights}, path)
        return path

    @classmethod
    def load(cls, path: str | Path, expected_task: str | None = None) -> "Laser":
        """Read a ``save`` file (torch.load weights_only=True) into an eval-mode model.

        Raises FileNotFoundError, ValueError on a format mismatch, and ValueError naming both
        tasks when expected_task is given and differs from (or is missing in) the file.
        """
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"LASER checkpoint not found: {path}")
        try:
            ckpt = torch.load(path, map_location="cpu", weights_only=True)
        except (RuntimeError, EOFError, pickle.UnpicklingError) as err:
            detail = " ".join(str(err).split())
            if "WeightsUnpickler error:" in detail:  # torch's advice to load with weights_only=False is not
                # for a file that Laser.save did not write: it would run whatever the file's pickle says
                detail = detail.split("WeightsUnpickler error:", 1)[1].split("Check the documentation", 1)[0].strip()
            raise ValueError(f"{path}: not a readable LASER checkpoint (corrupt, or not written by Laser.save: "
                             f"{detail})") from None
        fmt = ckpt.get("format") if isinstance(ckpt, dict) else None
        if fmt != FORMAT and fmt not in LEGACY_FORMATS:
            raise ValueError(f"{path}: checkpoint format {fmt!r} is not {FORMAT!r}")
        missing = sorted(set(_CKPT_KEYS) - set(ckpt))
        if missing:
            raise ValueError(f"{path}: checkpoint lacks keys {missing}")
        if expected_task is not None and ckpt["task"] != expected_task:
            raise ValueError(f"{path}: checkpoint is for task {ckpt['task']!r}, "
                             f"expected task {expected_task!r}")
        known = {f.name for f in dataclasses.fields(LaserConfig)}
        if set(ckpt["config"]) - known:
            raise ValueError(f"{path}: unknown config keys {sorted(set(ckpt['config']) - known)}")
        config = dict(ckpt["config"])
        if fmt in LEGACY_FORMATS:  # unbounded decoder, no stored box: the default box is unused
            config["decoder_output"] = "linear"
        model = cls(LaserConfig(**config), ckpt["action_dim"], ckpt["robot_state_dim"],
                    task=ckpt["task"])
        state = dict(ckpt["state_dict"])
        if fmt in LEGACY_FORMATS:
            state.update(action_low=model.action_low, action_high=model.action_high)
        model.load_state_dict(state)
        return model.eval()
