"""Online LASER: learn the latent action space while SAC learns the task (paper Sec. IV-C).

The paper (Sec. IV-C, Fig. 2 bottom): "An online LASER policy consists of an multi-layer
perceptron head followed by the LASER action decoder. The decoder shares the weights with the
decoder in the encoder-decoder LASER architecture. [...] we propagate gradients through the
decoder during policy training iterations." LASER is trained with Eq. 4 on (s_r, a, s_r') from the
policy's own replay buffer, alternating with policy updates. Here, with s_r = obs[..., :d_r]:

    actor     u ~ tanh(N(mu(s), sigma(s)))              (N, k), the latent Gaussian of the policy
              z = low + (u + 1) / 2 * (high - low)       (N, k), the fixed latent box [-3, 3]^k
              a = clamp_st(D(s_r, z), -1, 1)             (N, d_a), original units, sent to the env
    critics   Q(s, a) on ORIGINAL actions, as in standard SAC; the replay buffer stores a
    LASER     Laser.loss_terms(s_r, a, s_r') on replay batches (Eqs. 1-4); the SAME Laser module
              (encoder, decoder D, transition T) is the one inside the actor: shared weights.

Schedule (``OnlineConfig``; the paper gives none, all ours): SAC's warm-up (learning_starts) acts
uniformly in the original space, which gives LASER its first data. From ``laser_starts`` env steps
on, before every ``laser_every``-th policy gradient step, ``laser_steps`` LASER gradient steps run
on replay batches. At the first LASER phase the normalisers are fitted once on the whole replay
buffer and then kept fixed, so the space does not drift because its units change.

Entropy: SAC's entropy term is computed on the latent Gaussian (log-prob of the tanh-squashed
latent sample u), not on the decoded action: D maps k latent dims into d_a > k action dims, so the
decoded actions lie on a k-dim manifold and have no density on R^{d_a}; the latent Gaussian is the
distribution the agent actually samples. The target entropy therefore defaults to -k (-latent_dim).

Decoder gradient (``decoder_grad``): True (the paper) puts D's parameters in the actor's optimiser,
so actor-loss gradients update D as well as the LASER loss does. False (ablation) decodes with D's
parameters frozen: gradients still flow through D to the latent head, D only learns from Eq. 4.

Bounding: ``clamp_st`` clips to [-1, 1] in the forward pass (exactly what LatentActionWrapper does
when this LASER later drives a transfer task offline-style) and passes the gradient straight
through; a plain clamp would give saturated action dims zero actor gradient, and tanh would make
the env action differ from the D(s_r, z) that Eq. 1 trains. The replay buffer (LASER's data) only
ever holds clipped, in-bound actions, which pulls D back inside the box.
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
from laser_lib.vecenv import OverlappedUpdates

LASER_TERMS = ("rec", "dyn", "kl")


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
    latent_half_width: float = PRIOR_BOX  # policy's latent box [-w, w]^k: +-3 sigma of the N(0, 1)
    #   prior the KL term pulls the encoder to; fixed during training so the space does not shift
    box_window: int = 50_000  # newest replay rows the saved LASER's latent box is fitted on (ours)

    def __post_init__(self) -> None:
        self.hidden_sizes = tuple(int(h) for h in self.hidden_sizes)
        for name in ("latent_dim", "batch_size", "laser_every", "laser_steps", "box_window"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.laser_starts < 0 or not self.latent_half_width > 0:
            raise ValueError("laser_starts must be >= 0 and latent_half_width > 0")
        self.laser_config(seed=0)  # validates variant, sizes and learning rate

    def laser_config(self, seed: int) -> LaserConfig:
        """The ``LaserConfig`` of the online model (``seed`` seeds its weight init)."""
        return LaserConfig(variant=self.variant, latent_dim=self.latent_dim,
                           hidden_sizes=self.hidden_sizes, learning_rate=self.learning_rate,
                           batch_size=self.batch_size, seed=seed, progress=False)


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
    (N,) is that of the latent sample u (N, k) (see the module docstring for why).
    """

    def __init__(self, observation_space: spaces.Space, action_space: spaces.Box,
                 net_arch: list[int], features_extractor: nn.Module, features_dim: int, *,
                 laser: Laser, robot_state_dim: int, decoder_grad: bool, latent_half_width: float,
                 **actor_kwargs: Any) -> None:
        if actor_kwargs.get("use_sde"):
            raise ValueError("online LASER does not support gSDE (use_sde=True)")
        k = laser.latent_dim
        super().__init__(observation_space, spaces.Box(-1.0, 1.0, (k,), np.float32), net_arch,
                         features_extractor, features_dim, **actor_kwargs)
        self.original_action_space = action_space
        self.laser, self.robot_state_dim, self.decoder_grad = laser, robot_state_dim, decoder_grad
        self.register_buffer("latent_low", torch.full((k,), -float(latent_half_width)))
        self.register_buffer("latent_high", torch.full((k,), float(latent_half_width)))

    def policy_parameters(self) -> list[nn.Parameter]:
        """What the actor loss optimises: the head, plus D's weights when ``decoder_grad``."""
        head = [p for name, p in self.named_parameters() if not name.startswith("laser.")]
        return head + (list(self.laser.decoder.parameters()) if self.decoder_grad else [])

    def decode_latent(self, obs: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """Squashed latent u (N, k) in (-1, 1) and obs (N, d_o) -> action (N, d_a) in [-1, 1]."""
        z = self.latent_low + (u + 1.0) * 0.5 * (self.latent_high - self.latent_low)
        s_r = obs[..., : self.robot_state_dim].float()
        with nullcontext() if self.decoder_grad else _frozen(self.laser.decoder):
            return clamp_st(self.laser.decode_torch(s_r, z))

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
                      self.robot_state_dim, task=self.task)
        return LatentLaserActor(**kwargs, laser=laser, robot_state_dim=self.robot_state_dim,
                                decoder_grad=self.online.decoder_grad,
                                latent_half_width=self.online.latent_half_width).to(self.device)

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        self.actor.optimizer = self.optimizer_class(self.actor.policy_parameters(),
                                                    lr=lr_schedule(1), **self.optimizer_kwargs)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return dict(super()._get_constructor_parameters(), online=self.online, task=self.task,
                    robot_state_dim=self.robot_state_dim, laser_seed=self.laser_seed)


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
        self._laser_sums: dict[str, float] = {"rec": 0.0, "dyn": 0.0, "kl": 0.0, "n": 0}
        self._since_laser = self.online.laser_every  # so a phase runs at the first chance
        self._n_laser_updates = 0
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
        flat = {name: getattr(buf, name)[idx].reshape(n * buf.n_envs, -1)
                for name in ("observations", "actions", "next_observations")}
        return {"robot_state": flat["observations"][:, :d_r], "action": flat["actions"],
                "next_robot_state": flat["next_observations"][:, :d_r]}

    # ---------------------------------------------------------------- LASER updates
    def _laser_phase(self) -> None:
        """``laser_steps`` Eq. 4 steps on replay batches; normalisers fitted at the first one."""
        if not bool(self.laser.normalisers_fitted):
            self.laser.fit_normalisers(self._replay_rows())  # once: the space's units stay fixed
        d_r = self.robot_state_dim
        for _ in range(self.online.laser_steps):
            data = self.replay_buffer.sample(self.online.batch_size, env=self._vec_normalize_env)
            terms = self.laser.loss_terms(data.observations[:, :d_r], data.actions,
                                          data.next_observations[:, :d_r])
            for name in (*LASER_TERMS, "loss"):
                _check_finite(f"LASER {name}", terms[name])
            self.laser_optimizer.zero_grad()
            terms["loss"].backward()
            self.laser_optimizer.step()
            for name in LASER_TERMS:
                self._laser_sums[name] += terms[name].item()
            self._laser_sums["n"] += 1
        self._n_laser_updates += self.online.laser_steps

    def pop_laser_log(self) -> dict[str, float]:
        """Mean LASER rec/dyn/kl since the last call (NaN if no update happened); resets."""
        sums, n = self._laser_sums, self._laser_sums["n"]
        out = {f"laser_{k}": sums[k] / n if n else float("nan") for k in LASER_TERMS}
        self._laser_sums = {"rec": 0.0, "dyn": 0.0, "kl": 0.0, "n": 0}
        return out

    def save_laser(self, path: str | Path) -> Path:
        """Save the learned LASER (``Laser.save``) with its latent box fitted on the newest
        ``box_window`` replay rows and its task, ready for ``TrainConfig(action_space="laser")``.
        The model's own LASER is not modified (a copy is saved)."""
        laser = copy.deepcopy(self.laser).eval()
        laser.task = self.task
        if self.replay_buffer is not None and (self.replay_buffer.full or self.replay_buffer.pos):
            laser.fit_latent_box(self._replay_rows(self.online.box_window))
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
        for key, values in logs.items():
            self.logger.record(f"train/{key}", float(np.mean(values)))

    def _sac_step(self, gradient_step: int, batch_size: int) -> dict[str, float]:
        """One SAC gradient step as in SB3's SAC.train (entropy on the latent, finite checks)."""
        data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)
        discounts = data.discounts if data.discounts is not None else self.gamma
        actions_pi, log_prob = self.actor.action_log_prob(data.observations)
        log_prob = log_prob.reshape(-1, 1)  # latent log-prob: (B, 1)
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
