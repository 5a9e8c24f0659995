"""Online LASER: learn the latent action space while SAC learns the task (paper Sec. IV-C).

The paper (Sec. IV-C, Fig. 2 bottom): "An online LASER policy consists of an multi-layer
perceptron head followed by the LASER action decoder. The decoder shares the weights with the
decoder in the encoder-decoder LASER architecture. [...] we propagate gradients through the
decoder during policy training iterations." LASER is trained with Eq. 4 on (s_r, a, s_r') from the
policy's own replay buffer, alternating with policy updates. Here, with s_r = obs[..., :d_r]:

    actor     u ~ tanh(N(mu(s), sigma(s)))              (N, k), the latent Gaussian of the policy
              z = low + (u + 1) / 2 * (high - low)       (N, k), LASER's latent box (fitted, below)
              a = D(s_r, z)                              (N, d_a), original units, sent to the env;
                                                         inside [-1, 1] by D's tanh output layer
    critics   Q(s, a) on ORIGINAL actions, as in standard SAC; the replay buffer stores a
    LASER     Laser.loss_terms(s_r, a, s_r') on replay batches (Eqs. 1-4); the SAME Laser module
              (encoder, decoder D, transition T, normalisers, latent box) is the one inside the
              actor: shared weights, and the box the policy acts in is the one saved with it.

Schedule (``OnlineConfig``; the paper gives none, all ours): SAC's warm-up (learning_starts) acts
uniformly in the original space, which gives LASER its first data. At the first LASER phase (from
``laser_starts`` env steps on, before the first policy update) the normalisers are fitted on the
replay buffer, ``laser_warmup_steps`` Eq. 4 steps train LASER on it, and the latent box is fitted
to the encoder's means as the offline space's is (``Laser.fit_latent_box``), so the policy first
acts where the decoder has seen data. Then before every ``laser_every``-th policy gradient step
``laser_steps`` LASER steps run on replay batches, and every ``refit_every`` env steps the
normalisers are refitted on the whole replay buffer (``refit_rows="buffer"``) and the box on the
encoder's current means of the warm-up rows kept from the first fit (``box_data="warmup"``). The
normaliser refit is function-preserving (``Laser.refit_normalisers``: E, D, T are re-expressed in
the new units), so it changes how Eq. 1-2 weigh dims, never the decoded actions; the box refit does
move the policy's map u -> z, by how much is logged (``laser_refit_shift``, below).

Why the normalisers are refitted on the whole buffer, not on its newest ``box_window`` rows
(``refit_rows="newest"``, the first study's rule; issue 38, results/measurements/online_refit.md):
LASER's batches are drawn from the whole buffer, so the normaliser should describe those rows. The
policy holds some action entries at the box's edge, so in its newest rows such an entry is nearly
constant; a refit on them shrinks that entry's std, which multiplies its Eq. 1 weight 1/std^2 and
the size of the encoder's normalised input ((a - mean) / std) on the older rows, where it still
spreads. Under that rule Wipe diverged in 2 of 3 study seeds (laser_rec ~79,000 and ~185,000; with
the tanh decoder's errors bounded by 2 that needs an entry's std <= 0.019). Measured: continued
from one 50k checkpoint of Wipe, a refit on the newest 10k rows (two pinned entries, std 0.0044)
took laser_rec 0.30 -> 38,713 and laser_kl 12 -> 13,752 by 60k; on the whole buffer 0.275 and 11.7.
Fitted once on the warm-up rows (``refit_every=0``) the robot-state normaliser would keep the
warm-up's spread, which uniform actions barely give the arm (Wipe: largest robot-state std 0.027,
smallest at the 1e-3 floor): later states sit a 99th percentile of 22-49 stds from 0 under it.

The action std floor (``action_std_floor``, 0.1 of the action box's half-width; added 2026-12-23,
before any Exp3 run, after issue 38's validation run wipe-online-s1 was seen): the whole-buffer
refit keeps the normaliser on the rows LASER trains on until the replay buffer is full (1M rows).
After that the buffer is its newest 1M rows, and an entry the policy holds at one edge for long
stretches (wipe-online-s1's buffer at 300k: entry 5 has std 0.015 over the rows of 96k-160k, mean
1.00) can again get a std far below the 0.58 of the uniform warm-up; Exp3's Wipe runs pass 1M. The
floor caps Eq. 1's weight of an entry at 1/0.1^2 = 100, within what LASER took without blowing up
when its normaliser alone was shrunk (results/measurements/online_refit.md, "dose-response": weight
21 and 234 against 3,390, from which it degraded most). It binds in none of issue 38's validation
runs finished by then (smallest action std 0.18 and up), which ran without it, so their numbers
are the floored model's (``laser_lib.validation`` checks each run for it).

The latent box's width (``latent_box_sds``, issue 41's knob of the LASER space, default 0: the
widened-quantile box above): s > 0 sets each fitted box to the encoder means' mean +- s of their
stds per dim, as the offline spaces' ``latent_box_sds`` does once. Issue 41's other knob, SAC's
warm-up in latent space (``sac_warmup``), has no counterpart here: the online warm-up acts in the
original space, before any LASER exists.

Why the box is not refitted on the newest replay rows, as the offline box is on its data
(``box_data="replay"``, measured in results/measurements/online_space_wipe_s0_replaybox, quick
settings on wipe): the policy's own actions sit at the box's corners (its u saturates: 72-98% of
its action entries at the action box's edge), so their encoder means sit at the box's edge and
the widened-quantile refit moves the edge outward each time: the box's half-width went 5.8 ->
13.1 and laser_kl 25 -> 119 within 16k env steps. The uniform warm-up actions cover the whole
action box; their encoding is where the decoder must be able to reach, and it does not follow
the policy.

Entropy: SAC's entropy term is computed on the latent Gaussian (log-prob of the tanh-squashed
latent sample u), not on the decoded action: D maps k latent dims into d_a > k action dims, so the
decoded actions lie on a k-dim manifold and have no density on R^{d_a}; the latent Gaussian is the
distribution the agent actually samples. The target entropy therefore defaults to -k (-latent_dim).

Decoder gradient (``decoder_grad``): True (the paper) puts D's parameters in the actor's optimiser,
so actor-loss gradients update D as well as the LASER loss does. False (ablation) decodes with D's
parameters frozen: gradients still flow through D to the latent head, D only learns from Eq. 4.

Bounding: D's output layer is a tanh in action units (``LaserConfig.decoder_output = "tanh"``,
laser_lib/laser.py), so the action the env gets IS the D(s_r, z) that Eq. 1 trains, no z or weights
can put it outside [-1, 1], and the actor's gradient at the box's edge is dQ/da * (1 - tanh^2):
small but non-zero and pointing inwards when Q says so. ``decoder_output = "linear"`` is the
earlier design kept for comparison: an unbounded D with ``clamp_st`` (clip in the forward pass,
identity gradient), whose actor gradient can push D's outputs ever further outside the box where
the env clips them and Q no longer changes (the committed quick runs' laser_rec 249 -> 56,273;
with this module's fitted box and refits it still blew up: laser_rec 110,007 and laser_kl 79,105
at 20k env steps on wipe, results/measurements/online_space_wipe_s0_linear, against 0.92 and 34
with the tanh output, results/measurements/online_space_wipe_s0).

Logged per evaluation (``pop_laser_log``, curve.csv): laser_rec / laser_dyn / laser_kl (Eq. 1-3
means over the LASER steps since the last evaluation, warm-up steps excluded), laser_kl_dims (the
same KL per latent dim, ";"-joined), laser_edge_frac (share of the actor's decoded action entries
within 1% of the box's edge, over its update batches), laser_box_halfwidth (mean half-width of
the latent box now) and laser_refit_shift (mean |a_new - a_old| of the deterministic policy's
actions on a replay batch caused by the box refits since the last evaluation; NaN if none).
The normalisers at the evaluation (``normaliser_log``), so that a divergence can be traced to them
from the curve alone: laser_action_std_min / _max and laser_state_std_min / _max (the smallest and
largest std of the action and robot-state normalisers) and laser_rec_weight_max, the largest
weight b_rec / std_j^2 that Eq. 1's standardised squared error ((a_j - a_hat_j) / std_j)^2 gives
an action entry j (``Laser.loss_terms``).

Beside them, as on every curve (``agents.evaluate``, laser_lib/policy_stats.py), where the evaluated
deterministic policy acts: its latent z (``latent_actions``) against the box and the encoder means'
stats fitted with it, its decoded actions against the action box, and SAC's ent_coef.
"""

from __future__ import annotations

import copy
import math
from collections import defaultdict
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Iterator

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3 import SAC
from stable_baselines3.common.utils import polyak_update
from stable_baselines3.sac.policies import Actor, SACPolicy
from torch import nn
from torch.nn import functional as F

from laser_lib.envs import robot_state_dim
from laser_lib.laser import PRIOR_BOX, Laser, LaserConfig
from laser_lib.policy_stats import ACTION_EDGE_TOL
from laser_lib.vecenv import OverlappedUpdates

LASER_TERMS = ("rec", "dyn", "kl")
NORMALISER_LOG = ("laser_action_std_min", "laser_action_std_max", "laser_state_std_min",
                  "laser_state_std_max", "laser_rec_weight_max")  # OnlineLaserSAC.normaliser_log
REFIT_ROWS = ("buffer", "newest")  # OnlineConfig.refit_rows
# laser_edge_frac: an action entry within 1% of the box's half-width from its edge (the curves'
# eval_action_edge_frac uses the same tolerance on the evaluation's actions)
EDGE_TOL = ACTION_EDGE_TOL


@dataclass
class OnlineConfig:
    """Online LASER: the model and its update schedule. The paper gives none: all ours."""

    variant: str = "CDVAE"  # LASER variant (laser.VARIANTS); CDVAE is LASER (Sec. V-A)
    latent_dim: int = 4  # k; the paper's Wipe value (Exp4a), reused for Door (our choice)
    hidden_sizes: tuple[int, ...] = (256, 256)  # ReLU MLP widths of E, D, T (our choice)
    learning_rate: float = 1e-3  # Adam lr of the LASER loss (Eq. 4), as offline (our choice)
    batch_size: int = 256  # replay rows per LASER gradient step (our choice)
    laser_starts: int = 2_000  # env steps before the first LASER phase (ours: SAC's default warm-up,
    #   so the normalisers are fitted on uniform warm-up data before any policy update). Phases run
    #   inside SAC's updates, so never before SAC's learning_starts either.
    laser_every: int = 4  # policy gradient steps between LASER phases (ours)
    laser_steps: int = 1  # LASER gradient steps per phase: 1 per 4 policy steps (ours)
    decoder_grad: bool = True  # actor-loss gradients also update D (paper); False = ablation
    decoder_output: str = "tanh"  # D's output layer (LaserConfig.decoder_output): "tanh" stays in
    #   the action box; "linear" = the earlier unbounded D behind a straight-through clamp
    laser_warmup_steps: int = 500  # Eq. 4 steps on the warm-up data at the first LASER phase,
    #   before the box is fitted and the policy acts through D (ours; ~1 s on one core)
    fit_latent_box: bool = True  # fit the latent box to the encoder's means (as offline); False
    #   keeps the prior box [-latent_half_width, latent_half_width]^k for the whole run
    box_data: str = "warmup"  # rows whose encoder means the box is (re)fitted on: "warmup" = the
    #   uniform warm-up rows kept from the first fit (they cover the action box), "replay" = the
    #   newest box_window replay rows; measured: "replay" ratchets the box outward (module doc)
    latent_half_width: float = PRIOR_BOX  # prior box until the first fit: +-3 sigma of N(0, 1)
    refit_every: int = 10_000  # env steps between refits of normalisers and box; 0 = fit once
    box_window: int = 50_000  # newest replay rows each refit uses (ours)
    refit_rows: str = "buffer"  # rows the normalisers are refitted on: "buffer" = the whole replay
    #   buffer, the rows LASER's batches are drawn from; "newest" = the newest box_window rows (the
    #   first study's rule; measured: it shrank a saturated action entry's std and diverged, module doc)
    action_std_floor: float = 0.1  # each action entry's normaliser std >= this x the action box's
    #   half-width, so Eq. 1 weighs no entry over 1/0.1^2 = 100 (module doc; 0 = only laser.STD_FLOOR)
    latent_box_sds: float = 0.0  # issue 41's latent box: 0 = the widened-quantile box of each fit;
    #   s > 0 = after each box (re)fit, the encoder means' mean +- s of their stds per dim
    #   (Laser.set_latent_box_sds), as the offline spaces' latent_box_sds (module doc)

    # Fields added after checkpoints were pickled with this config -> the value those runs had, so a
    # resumed checkpoint keeps its own (pickle restores __dict__; the class default would fill the gap)
    ADDED_FIELDS: ClassVar[dict[str, Any]] = {"action_std_floor": 0.0, "latent_box_sds": 0.0}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update({**self.ADDED_FIELDS, **state})

    def __post_init__(self) -> None:
        self.hidden_sizes = tuple(int(h) for h in self.hidden_sizes)
        for name in ("latent_dim", "batch_size", "laser_every", "laser_steps", "box_window"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        for name in ("laser_starts", "laser_warmup_steps", "refit_every"):
            if int(getattr(self, name)) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if not self.latent_half_width > 0:
            raise ValueError(f"latent_half_width must be > 0, got {self.latent_half_width}")
        if self.box_data not in ("warmup", "replay"):
            raise ValueError(f"box_data must be 'warmup' or 'replay', got {self.box_data!r}")
        if self.refit_rows not in REFIT_ROWS:
            raise ValueError(f"refit_rows must be one of {REFIT_ROWS}, got {self.refit_rows!r}")
        if not 0.0 <= self.action_std_floor < 1.0:
            raise ValueError(f"action_std_floor must be in [0, 1), got {self.action_std_floor}")
        if not (np.isfinite(self.latent_box_sds) and self.latent_box_sds >= 0):
            raise ValueError(f"latent_box_sds must be finite and >= 0 (0: the quantile box), got {self.latent_box_sds}")
        if self.latent_box_sds and not self.fit_latent_box:
            raise ValueError("latent_box_sds sets the width of a fitted box; with fit_latent_box=False there is none")
        self.laser_config(seed=0)  # validates variant, sizes, learning rate and decoder_output

    def laser_config(self, seed: int) -> LaserConfig:
        """The ``LaserConfig`` of the online model (``seed`` seeds its weight init)."""
        return LaserConfig(variant=self.variant, latent_dim=self.latent_dim,
                           hidden_sizes=self.hidden_sizes, learning_rate=self.learning_rate,
                           batch_size=self.batch_size, seed=seed, progress=False,
                           decoder_output=self.decoder_output)


@contextmanager
def _frozen(module: nn.Module) -> Iterator[None]:
    """Record the forward pass without ``module``'s parameters: gradients pass through it to its
    inputs but none reach (or accumulate in) the parameters."""
    flags = [p.requires_grad for p in module.parameters()]
    module.requires_grad_(False)
    try:
        yield
    finally:
        for p, flag in zip(module.parameters(), flags):
            p.requires_grad_(flag)


def clamp_st(x: torch.Tensor, low: float = -1.0, high: float = 1.0) -> torch.Tensor:
    """Clamp in the forward pass, identity gradient in the backward pass (straight-through)."""
    return x + (x.clamp(low, high) - x).detach()


class LatentLaserActor(Actor):
    """SAC actor = MLP head with a tanh-Gaussian over the k-dim latent -> LASER decoder D(s_r, z).

    ``forward`` / ``action_log_prob`` return ORIGINAL actions (N, d_a) in [-1, 1]; the log-prob
    (N,) is that of the latent sample u (N, k) (see the module docstring for why). The latent box
    is LASER's own (``laser.latent_low`` / ``latent_high``), the one saved with it.
    """

    def __init__(self, observation_space: spaces.Space, action_space: spaces.Box,
                 net_arch: list[int], features_extractor: nn.Module, features_dim: int, *,
                 laser: Laser, robot_state_dim: int, decoder_grad: bool,
                 **actor_kwargs: Any) -> None:
        if actor_kwargs.get("use_sde"):
            raise ValueError("online LASER does not support gSDE (use_sde=True)")
        k = laser.latent_dim
        super().__init__(observation_space, spaces.Box(-1.0, 1.0, (k,), np.float32), net_arch,
                         features_extractor, features_dim, **actor_kwargs)
        self.original_action_space = action_space
        self.laser, self.robot_state_dim, self.decoder_grad = laser, robot_state_dim, decoder_grad

    def policy_parameters(self) -> list[nn.Parameter]:
        """What the actor loss optimises: the head, plus D's weights when ``decoder_grad``."""
        head = [p for name, p in self.named_parameters() if not name.startswith("laser.")]
        return head + (list(self.laser.decoder.parameters()) if self.decoder_grad else [])

    def decode_latent(self, obs: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """Squashed latent u (N, k) in (-1, 1) and obs (N, d_o) -> action (N, d_a) in [-1, 1]."""
        z = self.in_box(u)
        s_r = obs[..., : self.robot_state_dim].float()
        with nullcontext() if self.decoder_grad else _frozen(self.laser.decoder):
            a = self.laser.decode_torch(s_r, z)
        return clamp_st(a) if self.laser.config.decoder_output == "linear" else a

    def in_box(self, u: torch.Tensor) -> torch.Tensor:
        """Squashed latent u (N, k) in (-1, 1) -> z (N, k) in LASER's latent box."""
        low, high = self.laser.latent_low, self.laser.latent_high
        return low + (u + 1.0) * 0.5 * (high - low)

    def latent_action(self, obs: torch.Tensor, deterministic: bool = True) -> torch.Tensor:
        """The latent z (N, k) in LASER's box that ``forward`` decodes for obs (N, d_o)."""
        mean, log_std, _ = self.get_action_dist_params(obs)
        return self.in_box(self.action_dist.actions_from_params(mean, log_std, deterministic=deterministic))

    def latent_action_log_prob(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Sampled latent u (N, k) in (-1, 1) and its tanh-Gaussian log-prob (N,)."""
        mean, log_std, _ = self.get_action_dist_params(obs)
        return self.action_dist.log_prob_from_params(mean, log_std)

    def forward(self, obs: torch.Tensor, deterministic: bool = False) -> torch.Tensor:
        mean, log_std, _ = self.get_action_dist_params(obs)
        u = self.action_dist.actions_from_params(mean, log_std, deterministic=deterministic)
        return self.decode_latent(obs, u)

    def action_log_prob(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        u, log_prob = self.latent_action_log_prob(obs)
        return self.decode_latent(obs, u), log_prob


class OnlineLaserPolicy(SACPolicy):
    """SACPolicy whose actor is ``LatentLaserActor``; critics are SB3's, on original actions.

    The actor's optimiser holds ``actor.policy_parameters()`` (head, and D if decoder_grad); the
    LASER optimiser lives in ``OnlineLaserSAC``.
    """

    def __init__(self, observation_space: spaces.Space, action_space: spaces.Box, lr_schedule: Any,
                 *, online: OnlineConfig | None = None, robot_state_dim: int = 0,
                 task: str | None = None, laser_seed: int = 0, **kwargs: Any) -> None:
        self.online, self.robot_state_dim = online or OnlineConfig(), int(robot_state_dim)
        self.task, self.laser_seed = task, int(laser_seed)
        super().__init__(observation_space, action_space, lr_schedule, **kwargs)

    def make_actor(self, features_extractor: nn.Module | None = None) -> LatentLaserActor:
        kwargs = self._update_features_extractor(self.actor_kwargs, features_extractor)
        laser = Laser(self.online.laser_config(self.laser_seed), self.action_space.shape[0],
                      self.robot_state_dim, task=self.task, action_low=self.action_space.low,
                      action_high=self.action_space.high)
        w = float(self.online.latent_half_width)
        laser.latent_low.fill_(-w)  # the prior box until the first fit (OnlineConfig)
        laser.latent_high.fill_(w)
        return LatentLaserActor(**kwargs, laser=laser, robot_state_dim=self.robot_state_dim,
                                decoder_grad=self.online.decoder_grad).to(self.device)

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        self.actor.optimizer = self.optimizer_class(self.actor.policy_parameters(),
                                                    lr=lr_schedule(1), **self.optimizer_kwargs)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return dict(super()._get_constructor_parameters(), online=self.online, task=self.task,
                    robot_state_dim=self.robot_state_dim, laser_seed=self.laser_seed)


def _empty_sums() -> dict[str, Any]:
    """Accumulators of pop_laser_log: LASER terms, per-dim KL, edge counts, refit shifts."""
    return {"rec": 0.0, "dyn": 0.0, "kl": 0.0, "kl_dims": 0.0, "n": 0, "edge": 0, "edge_n": 0,
            "refit_shift": 0.0, "n_refits": 0}


def _check_finite(name: str, value: torch.Tensor) -> None:
    if not torch.isfinite(value).all():
        raise FloatingPointError(f"non-finite {name} loss ({value.item()})")


class OnlineLaserSAC(OverlappedUpdates, SAC):
    """SAC acting through an online-learned LASER decoder (paper Sec. IV-C; module docstring).

    Args (beyond SAC's): ``online`` (OnlineConfig or a dict of its fields), ``task`` (the env's
    task, stored in the saved LASER) and ``robot_state_dim`` (d_r: s_r = obs[..., :d_r]).
    The env's action space must be Box[-1, 1] (the original spaces of all tasks here).
    """

    policy_aliases: ClassVar[dict[str, type]] = {"MlpPolicy": OnlineLaserPolicy}
    policy: OnlineLaserPolicy
    actor: LatentLaserActor

    def __init__(self, policy: Any, env: Any, *, online: OnlineConfig | dict | None = None,
                 task: str | None = None, robot_state_dim: int | None = None, **kwargs: Any) -> None:
        self.online = online if isinstance(online, OnlineConfig) else OnlineConfig(**(online or {}))
        self.task, self.robot_state_dim = task, robot_state_dim
        self._laser_sums: dict[str, Any] = _empty_sums()
        self._since_laser = self.online.laser_every  # so a phase runs at the first chance
        self._n_laser_updates = 0
        self._next_refit: int | None = None  # env steps of the next refit (None: not scheduled)
        self._warmup_rows: dict[str, np.ndarray] | None = None  # the first fit's rows (box_data)
        self._n_refits = 0
        super().__init__(policy, env, **kwargs)

    @property
    def laser(self) -> Laser:
        """The LASER shared by the actor (its decoder) and the LASER loss."""
        return self.policy.actor.laser

    def _setup_model(self) -> None:
        if self.robot_state_dim is None:
            raise ValueError("OnlineLaserSAC needs robot_state_dim")
        space = self.action_space
        if not (np.all(space.low == -1.0) and np.all(space.high == 1.0)):
            raise ValueError(f"online LASER needs a Box[-1, 1] action space, got {space}")
        if self.optimize_memory_usage:
            raise ValueError("online LASER reads next_observations: optimize_memory_usage=False")
        if self.target_entropy == "auto":  # entropy of the k-dim latent Gaussian (module doc)
            self.target_entropy = -float(self.online.latent_dim)
        self.policy_kwargs = dict(self.policy_kwargs, online=self.online, task=self.task,
                                  robot_state_dim=int(self.robot_state_dim),
                                  laser_seed=0 if self.seed is None else int(self.seed))
        super()._setup_model()
        self.laser_optimizer = torch.optim.Adam(self.laser.parameters(),
                                                lr=self.online.learning_rate)

    # ---------------------------------------------------------------- save / load
    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "laser_optimizer"]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state_dicts, variables = super()._get_torch_save_params()
        return [*state_dicts, "laser_optimizer"], variables

    # ---------------------------------------------------------------- replay data
    def _replay_rows(self, newest: int | None = None) -> dict[str, np.ndarray]:
        """(s_r, a, s_r') of the replay buffer (all, or about the ``newest`` rows) as numpy."""
        buf, d_r = self.replay_buffer, self.robot_state_dim
        n = buf.buffer_size if buf.full else buf.pos
        if newest is not None:
            n = min(n, math.ceil(newest / buf.n_envs))
        idx = (buf.pos - 1 - np.arange(n)) % buf.buffer_size
        flat = {name: getattr(buf, name)[idx, :, :cols].reshape(n * buf.n_envs, -1)  # s_r only: a copy
                for name, cols in (("observations", d_r), ("actions", None), ("next_observations", d_r))}
        return {"robot_state": flat["observations"], "action": flat["actions"],
                "next_robot_state": flat["next_observations"]}

    # ---------------------------------------------------------------- LASER updates
    def _laser_phase(self) -> None:
        """``laser_steps`` Eq. 4 steps on replay batches; the first phase first fits the space
        (``_first_fit``), and a due refit (``refit_every``) runs before the steps."""
        if not bool(self.laser.normalisers_fitted):
            self._first_fit()
        elif self._next_refit is not None and self.num_timesteps >= self._next_refit:
            self._refit_space()
        for _ in range(self.online.laser_steps):
            terms = self._laser_step()
            for name in LASER_TERMS:
                self._laser_sums[name] += terms[name].item()
            self._laser_sums["kl_dims"] = self._laser_sums["kl_dims"] + terms["kl_dims"].detach().cpu().numpy()
            self._laser_sums["n"] += 1

    def _laser_step(self) -> dict[str, torch.Tensor]:
        """One Eq. 4 gradient step of LASER on a replay batch; returns its loss terms."""
        d_r = self.robot_state_dim
        data = self.replay_buffer.sample(self.online.batch_size, env=self._vec_normalize_env)
        terms = self.laser.loss_terms(data.observations[:, :d_r], data.actions,
                                      data.next_observations[:, :d_r])
        for name in (*LASER_TERMS, "loss"):
            _check_finite(f"LASER {name}", terms[name])
        self.laser_optimizer.zero_grad()
        terms["loss"].backward()
        self.laser_optimizer.step()
        self._n_laser_updates += 1
        return terms

    def _first_fit(self) -> None:
        """Normalisers from the replay buffer (the warm-up data), ``laser_warmup_steps`` Eq. 4
        steps, then the latent box from the encoder's means (module docstring)."""
        rows = self._replay_rows(self.online.box_window)
        self._warmup_rows = rows if self.online.box_data == "warmup" else None
        self.laser.fit_normalisers(rows, self.online.action_std_floor)
        for _ in range(self.online.laser_warmup_steps):
            self._laser_step()  # not logged: the curve's LASER terms are those of the online phase
        if self.online.fit_latent_box:
            self._fit_box(rows)
        every = self.online.refit_every
        self._next_refit = self.num_timesteps + every if every else None

    @torch.no_grad()
    def _refit_space(self) -> None:
        """Refit normalisers (function-preserving) on the ``refit_rows`` rows and the latent box on
        the ``box_data`` rows; log how far the box refit moved the policy's actions."""
        window = self.online.box_window
        self.laser.refit_normalisers(self._replay_rows(None if self.online.refit_rows == "buffer" else window),
                                     self.online.action_std_floor)
        if self.online.fit_latent_box:
            obs = self.replay_buffer.sample(self.online.batch_size, env=self._vec_normalize_env).observations
            before = self.actor(obs, deterministic=True)
            self._fit_box(self._replay_rows(window) if self._warmup_rows is None else self._warmup_rows)
            shift = (self.actor(obs, deterministic=True) - before).abs().mean().item()
            self._laser_sums["refit_shift"] += shift
            self._laser_sums["n_refits"] += 1
        self._n_refits += 1
        self._next_refit = self.num_timesteps + self.online.refit_every

    def _fit_box(self, rows: dict[str, np.ndarray]) -> None:
        """The latent box from the encoder's means on ``rows`` (``Laser.fit_latent_box``), then, with
        ``latent_box_sds`` > 0, its width set to that many of their stds (issue 41's choice)."""
        self.laser.fit_latent_box(rows)
        if self.online.latent_box_sds:
            self.laser.set_latent_box_sds(self.online.latent_box_sds)

    def pop_laser_log(self) -> dict[str, Any]:
        """The LASER terms since the last call (NaN if none; module docstring); resets them."""
        sums, n, n_refits = self._laser_sums, self._laser_sums["n"], self._laser_sums["n_refits"]
        out: dict[str, Any] = {f"laser_{k}": sums[k] / n if n else float("nan") for k in LASER_TERMS}
        out["laser_kl_dims"] = ";".join(f"{v:.4g}" for v in sums["kl_dims"] / n) if n else float("nan")
        edge_n = sums["edge_n"]
        out["laser_edge_frac"] = sums["edge"] / edge_n if edge_n else float("nan")
        out["laser_box_halfwidth"] = float(((self.laser.latent_high - self.laser.latent_low) / 2).mean())
        out["laser_refit_shift"] = sums["refit_shift"] / n_refits if n_refits else float("nan")
        out.update(self.normaliser_log())
        self._laser_sums = _empty_sums()
        return out

    @torch.no_grad()
    def latent_actions(self, obs: np.ndarray) -> np.ndarray:
        """The deterministic policy's latent actions z (N, k) for observations (N, d_o): the z its
        ``predict(obs, deterministic=True)`` decodes (the curves' latent columns, agents.evaluate)."""
        obs_t, _ = self.policy.obs_to_tensor(np.asarray(obs, dtype=np.float32))
        return self.actor.latent_action(obs_t, deterministic=True).cpu().numpy().astype(np.float64)

    def normaliser_log(self) -> dict[str, float]:
        """The normalisers now (module docstring, "Logged"): smallest / largest action and robot-state
        std, and the largest weight b_rec / std_j^2 Eq. 1 gives an action entry j; NaN before the
        first fit."""
        laser = self.laser
        if not bool(laser.normalisers_fitted):
            return {name: float("nan") for name in NORMALISER_LOG}
        a_std, s_std = laser.action_std.double(), laser.state_std.double()
        return {"laser_action_std_min": float(a_std.min()), "laser_action_std_max": float(a_std.max()),
                "laser_state_std_min": float(s_std.min()), "laser_state_std_max": float(s_std.max()),
                "laser_rec_weight_max": float(laser.config.betas[0] / a_std.min() ** 2)}

    def save_laser(self, path: str | Path) -> Path:
        """Save the learned LASER (``Laser.save``) as the policy uses it (its normalisers and the
        latent box the policy acts in) with its task, ready for ``TrainConfig(action_space=
        "laser")``. The model's own LASER is not modified (a copy is saved)."""
        laser = copy.deepcopy(self.laser).eval()
        laser.task = self.task
        return laser.save(path)

    # ---------------------------------------------------------------- SAC updates
    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        """SB3's SAC update loop, with LASER phases interleaved on the OnlineConfig schedule."""
        self.policy.set_training_mode(True)
        optimizers = [self.actor.optimizer, self.critic.optimizer]
        if self.ent_coef_optimizer is not None:
            optimizers.append(self.ent_coef_optimizer)
        self._update_learning_rate(optimizers)
        logs: dict[str, list[float]] = defaultdict(list)
        for gradient_step in range(gradient_steps):
            if self.num_timesteps >= self.online.laser_starts and \
                    self._since_laser >= self.online.laser_every:
                self._laser_phase()
                self._since_laser = 0
            for key, value in self._sac_step(gradient_step, batch_size).items():
                logs[key].append(value)
            self._since_laser += 1
        self._n_updates += gradient_steps
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/n_laser_updates", self._n_laser_updates, exclude="tensorboard")
        self.logger.record("train/n_laser_refits", self._n_refits, exclude="tensorboard")
        for key, values in logs.items():
            self.logger.record(f"train/{key}", float(np.mean(values)))

    def _count_edge(self, actions: torch.Tensor) -> None:
        """Add the actor's action entries (B, d_a) within EDGE_TOL of the [-1, 1] box's edge."""
        self._laser_sums["edge"] += int((actions.abs() >= 1.0 - EDGE_TOL).sum())
        self._laser_sums["edge_n"] += actions.numel()

    def _sac_step(self, gradient_step: int, batch_size: int) -> dict[str, float]:
        """One SAC gradient step as in SB3's SAC.train (entropy on the latent, finite checks)."""
        data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)
        discounts = data.discounts if data.discounts is not None else self.gamma
        actions_pi, log_prob = self.actor.action_log_prob(data.observations)
        log_prob = log_prob.reshape(-1, 1)  # latent log-prob: (B, 1)
        self._count_edge(actions_pi.detach())
        out: dict[str, float] = {}
        if self.ent_coef_optimizer is not None and self.log_ent_coef is not None:
            ent_coef = torch.exp(self.log_ent_coef.detach())
            ent_coef_loss = -(self.log_ent_coef * (log_prob + self.target_entropy).detach()).mean()
            _check_finite("entropy coefficient", ent_coef_loss)
            self.ent_coef_optimizer.zero_grad()
            ent_coef_loss.backward()
            self.ent_coef_optimizer.step()
            out["ent_coef_loss"] = ent_coef_loss.item()
        else:
            ent_coef = self.ent_coef_tensor
        out["ent_coef"] = ent_coef.item()
        with torch.no_grad():
            next_actions, next_log_prob = self.actor.action_log_prob(data.next_observations)
            next_q = torch.cat(self.critic_target(data.next_observations, next_actions), dim=1)
            next_q = next_q.min(dim=1, keepdim=True)[0] - ent_coef * next_log_prob.reshape(-1, 1)
            target_q = data.rewards + (1 - data.dones) * discounts * next_q
        current_q = self.critic(data.observations, data.actions)
        critic_loss = 0.5 * sum(F.mse_loss(q, target_q) for q in current_q)
        _check_finite("critic", critic_loss)
        self.critic.optimizer.zero_grad()
        critic_loss.backward()
        self.critic.optimizer.step()
        q_pi = torch.cat(self.critic(data.observations, actions_pi), dim=1)
        actor_loss = (ent_coef * log_prob - q_pi.min(dim=1, keepdim=True)[0]).mean()
        _check_finite("actor", actor_loss)
        self.actor.optimizer.zero_grad()  # head (+ D): clears grads a LASER step left on D
        actor_loss.backward()
        self.actor.optimizer.step()
        if gradient_step % self.target_update_interval == 0:  # SB3's per-call indexing
            polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
            polyak_update(self.batch_norm_stats, self.batch_norm_stats_target, 1.0)
        return dict(out, critic_loss=critic_loss.item(), actor_loss=actor_loss.item())


def online_model_kwargs(cfg: Any, venv: Any) -> dict[str, Any]:
    """Extra ``OnlineLaserSAC`` kwargs for ``agents.TrainConfig`` ``cfg`` (action_space="online")."""
    del venv  # the action-space check happens in OnlineLaserSAC._setup_model
    return {"online": OnlineConfig(**cfg.online), "task": cfg.env_task,
            "robot_state_dim": robot_state_dim(cfg.env_task)}
