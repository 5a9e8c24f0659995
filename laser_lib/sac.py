"""A lean SAC update on stable-baselines3's own modules: the same maths as ``SAC.train``, less Python.

``LeanUpdate(model).train(gradient_steps, batch_size)`` runs ``gradient_steps`` updates of an SB3
``SAC`` model with the model's actor, critic, critic_target, log_ent_coef, their optimizers and its
``ReplayBuffer``, so policy, buffer and checkpoint formats stay SB3's. It is the update of
``SAC.train`` (stable-baselines3 2.x, Haarnoja et al. 2018, Algorithm 1) op for op, with the same
calls to NumPy's and torch's random streams in the same order, so for the same seed and buffer the
weights after any number of updates are bitwise the same (``tests/test_agents.py``). What it leaves
out is Python around that maths, 6-11% of an update on this CPU (batch 128, [256, 256], one
thread; the rest is the maths itself; see "Training throughput" in the README):

- torch.distributions objects: SB3 builds a ``Normal`` per actor call, whose argument validation
  runs its own small tensor ops (isnan, comparisons, all()) twice per call; here the tanh-Gaussian
  sample and log-density are written out with ``Normal``'s own formulas (``_tanh_gaussian``);
- per-update bookkeeping: four ``.item()`` calls, ``set_training_mode`` and the logger; the losses
  are kept as tensors and logged (and checked for NaN/inf) once per ``train`` call;
- the replay sample: one gather from the flattened (step x env) rows instead of five 2-D
  fancy-index copies plus ``torch.tensor`` copies (the same rows, the same random indices);
- the target-critic Polyak update: torch's ``_foreach`` kernels over all parameters at once;
- ``Optimizer.step``'s and ``zero_grad``'s wrappers (``adam_step``: the same functional ``adam()``
  call with the same arguments).

``LeanUpdate.supports(model)`` says whether a model is one this covers (SB3's ``Actor`` without
gSDE, flatten features, a plain non-memory-optimised ``ReplayBuffer``, no VecNormalize, no n-step
returns, no batch norm); ``agents.CheckedSAC`` falls back to SB3's ``train`` otherwise.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch
from torch.nn import functional as F

# SB3's clamp of the actor's log-std (stable_baselines3.sac.policies.LOG_STD_MIN / MAX)
LOG_STD_MIN, LOG_STD_MAX = -20, 2
_LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))  # Normal.log_prob's constant, computed as torch does
# Layers whose output depends on train()/eval(): SB3's train switches modes, the lean update does not
_MODE_DEPENDENT = (torch.nn.modules.dropout._DropoutNd, torch.nn.modules.batchnorm._BatchNorm)


def _tanh_gaussian(mean: torch.Tensor, log_std: torch.Tensor, epsilon: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Reparameterised sample of tanh(N(mean, exp(log_std))) and its log-density, as SB3 computes them.

    Args:
        mean, log_std: (B, A) Gaussian parameters (log_std already clamped).
        epsilon: SB3's squash-correction epsilon (1e-6).
    Returns:
        action (B, A) in (-1, 1) and log_prob (B,) in nats. The ops are those of SB3's
        ``SquashedDiagGaussianDistribution.log_prob_from_params`` over torch's ``Normal.rsample``
        and ``Normal.log_prob`` in the same order (bitwise the same values and gradients);
        ``ones_like(mean) * exp(log_std)`` there is exactly ``exp(log_std)`` broadcast, here.
    """
    std = torch.ones_like(mean) * log_std.exp()
    eps = torch.empty(mean.shape, dtype=mean.dtype).normal_()  # Normal.rsample's draw
    gaussian = mean + eps * std
    var = std**2
    log_prob = -((gaussian - mean) ** 2) / (2 * var) - std.log() - _LOG_SQRT_2PI
    log_prob = log_prob.sum(dim=1)
    action = torch.tanh(gaussian)
    log_prob -= torch.sum(torch.log(1 - action**2 + epsilon), dim=1)  # tanh's change of variables
    return action, log_prob


def adam_step(opt: torch.optim.Optimizer) -> None:
    """``opt.step()`` for a torch ``Adam``: the functional ``torch.optim.adam.adam`` call that
    ``Adam.step`` makes, with the same arguments (so the same kernel and bitwise the same update),
    without ``Optimizer.step``'s wrapper (profiling, hook lookup, per-group list building: ~85 us of
    a ~290 us critic step on this CPU). Its post-step hooks run as the wrapper runs them. Falls back
    to ``opt.step()`` for anything else: other optimizers, several groups, pre-step or global
    hooks, the first step (Adam creates its state there), missing gradients, complex parameters.
    """
    from torch.optim import optimizer as optim_module
    from torch.optim.adam import adam

    groups = opt.param_groups
    if (type(opt) is not torch.optim.Adam or len(groups) != 1 or opt._optimizer_step_pre_hooks
            or optim_module._global_optimizer_pre_hooks or optim_module._global_optimizer_post_hooks
            or getattr(opt, "grad_scale", None) is not None or getattr(opt, "found_inf", None) is not None):
        opt.step()
        return
    group, state = groups[0], opt.state
    params = group["params"]
    if any(p.grad is None or p not in state or p.is_complex() for p in params) or group["amsgrad"]:
        opt.step()
        return
    states = [state[p] for p in params]
    beta1, beta2 = group["betas"]
    with torch.no_grad():  # Adam.step runs with grad mode off (differentiable=False)
        adam(params, [p.grad for p in params], [s["exp_avg"] for s in states],
             [s["exp_avg_sq"] for s in states], [], [s["step"] for s in states],
             amsgrad=False, has_complex=False, beta1=beta1, beta2=beta2, lr=group["lr"],
             weight_decay=group["weight_decay"], eps=group["eps"], maximize=group["maximize"],
             foreach=group["foreach"], capturable=group["capturable"],
             differentiable=group["differentiable"], fused=group["fused"], grad_scale=None,
             found_inf=None, decoupled_weight_decay=group["decoupled_weight_decay"])
    for hook in opt._optimizer_step_post_hooks.values():
        hook(opt, (), {})


def zero_grad(opt: torch.optim.Optimizer) -> None:
    """``opt.zero_grad()`` (set_to_none=True, torch's default) without its profiling wrapper."""
    for group in opt.param_groups:
        for p in group["params"]:
            p.grad = None


class LeanUpdate:
    """SB3's SAC update for ``model`` (a ``stable_baselines3.SAC``), without the per-update Python.

    Holds references to the model's modules, optimizers and buffer, never copies: the model (its
    ``save``, ``load``, ``predict``) sees every update. Build one per ``train`` call or keep it:
    it reads the buffer's fill level at each sample.
    """

    def __init__(self, model: Any):
        if not self.supports(model):
            raise ValueError("LeanUpdate covers SB3's SAC with an MlpPolicy-like Actor, a plain "
                             "ReplayBuffer and no VecNormalize/gSDE/n-step; use SAC.train")
        self.model = model
        self.actor, self.critic, self.critic_target = model.actor, model.critic, model.critic_target
        self.epsilon = float(self.actor.action_dist.epsilon)
        self.critic_params = list(self.critic.parameters())
        self.target_params = list(self.critic_target.parameters())

    @staticmethod
    def supports(model: Any) -> bool:
        """Whether ``model``'s update is the one ``LeanUpdate`` reproduces (else use SB3's train)."""
        from stable_baselines3.common.buffers import ReplayBuffer
        from stable_baselines3.common.distributions import SquashedDiagGaussianDistribution
        from stable_baselines3.common.torch_layers import FlattenExtractor
        from stable_baselines3.sac.policies import Actor

        actor, critic, buffer = model.actor, model.critic, model.replay_buffer
        return (type(actor) is Actor and not model.use_sde
                and isinstance(actor.action_dist, SquashedDiagGaussianDistribution)
                and type(actor.features_extractor) is FlattenExtractor
                and type(critic.features_extractor) is FlattenExtractor
                and type(buffer) is ReplayBuffer and not buffer.optimize_memory_usage
                and model._vec_normalize_env is None and not model.batch_norm_stats
                and getattr(buffer, "n_steps", 1) == 1 and model.device.type == "cpu"
                and not any(isinstance(mod, _MODE_DEPENDENT) for mod in model.policy.modules()))

    # ------------------------------------------------------------------ pieces of one update

    def sample(self, batch_size: int) -> tuple[torch.Tensor, ...]:
        """One replay batch: obs (B, O), actions (B, A), next_obs (B, O), dones (B, 1), rewards (B, 1).

        ``ReplayBuffer.sample``'s two random draws in its order (rows, then envs), the same rows.
        """
        buf = self.model.replay_buffer
        upper = buf.buffer_size if buf.full else buf.pos
        rows = np.random.randint(0, upper, size=batch_size)
        envs = np.random.randint(0, high=buf.n_envs, size=(batch_size,))
        flat = rows * buf.n_envs + envs  # index into the (step x env) rows

        def take(array: np.ndarray) -> np.ndarray:
            return array.reshape(buf.buffer_size * buf.n_envs, -1).take(flat, axis=0)

        dones = take(buf.dones) * (1 - take(buf.timeouts))  # SB3: only dones not due to timeouts
        return tuple(torch.from_numpy(a) for a in (take(buf.observations), take(buf.actions),
                                                   take(buf.next_observations), dones, take(buf.rewards)))

    def action_log_prob(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``Actor.action_log_prob``: sampled action (B, A) and its log-density (B,)."""
        actor = self.actor
        latent = actor.latent_pi(actor.features_extractor(obs.float()))
        log_std = torch.clamp(actor.log_std(latent), LOG_STD_MIN, LOG_STD_MAX)
        return _tanh_gaussian(actor.mu(latent), log_std, self.epsilon)

    def q_values(self, critic: torch.nn.Module, obs: torch.Tensor, actions: torch.Tensor) -> tuple[torch.Tensor, ...]:
        """``ContinuousCritic.forward``: one (B, 1) Q-value per critic network."""
        return critic(obs, actions)

    def polyak(self) -> None:
        """target <- (1 - tau) target + tau critic, SB3's ``polyak_update`` in two foreach kernels."""
        tau = self.model.tau
        with torch.no_grad():
            torch._foreach_mul_(self.target_params, 1 - tau)
            torch._foreach_add_(self.target_params, self.critic_params, alpha=tau)

    # ------------------------------------------------------------------ the update

    def step(self, gradient_step: int, batch_size: int) -> tuple[torch.Tensor, ...]:
        """One SAC update (``SAC.train``'s loop body); returns detached (actor loss, critic loss,
        entropy-coefficient loss or None when the coefficient is fixed, entropy coefficient)."""
        m = self.model
        obs, actions, next_obs, dones, rewards = self.sample(batch_size)
        actions_pi, log_prob = self.action_log_prob(obs)
        log_prob = log_prob.reshape(-1, 1)
        ent_coef_loss = None
        if m.ent_coef_optimizer is not None and m.log_ent_coef is not None:
            ent_coef = torch.exp(m.log_ent_coef.detach())
            ent_coef_loss = -(m.log_ent_coef * (log_prob + m.target_entropy).detach()).mean()
            zero_grad(m.ent_coef_optimizer)
            ent_coef_loss.backward()
            adam_step(m.ent_coef_optimizer)
        else:
            ent_coef = m.ent_coef_tensor
        with torch.no_grad():  # soft Bellman target (SAC Eq. 3 with the clipped double-Q minimum)
            next_actions, next_log_prob = self.action_log_prob(next_obs)
            next_q = torch.cat(self.q_values(self.critic_target, next_obs, next_actions), dim=1)
            next_q, _ = torch.min(next_q, dim=1, keepdim=True)
            next_q = next_q - ent_coef * next_log_prob.reshape(-1, 1)
            target_q = rewards + (1 - dones) * m.gamma * next_q
        current_q = self.q_values(self.critic, obs, actions)
        critic_loss = 0.5 * sum(F.mse_loss(q, target_q) for q in current_q)
        zero_grad(self.critic.optimizer)
        critic_loss.backward()
        adam_step(self.critic.optimizer)  # CheckedSAC's hook freezes the critics' weights until the actor's step
        q_pi = torch.cat(self.q_values(self.critic, obs, actions_pi), dim=1)
        min_q_pi, _ = torch.min(q_pi, dim=1, keepdim=True)
        actor_loss = (ent_coef * log_prob - min_q_pi).mean()
        zero_grad(self.actor.optimizer)
        actor_loss.backward()
        adam_step(self.actor.optimizer)
        if gradient_step % m.target_update_interval == 0:  # SB3 counts within one train call
            self.polyak()
        ent_loss = ent_coef_loss.detach() if ent_coef_loss is not None else None
        return actor_loss.detach(), critic_loss.detach(), ent_loss, ent_coef.detach().reshape(())

    def train(self, gradient_steps: int, batch_size: int) -> dict[str, float]:
        """``gradient_steps`` updates; returns the means SB3's ``train`` logs (actor_loss,
        critic_loss, ent_coef, and ent_coef_loss when the coefficient is learned)."""
        m = self.model
        optimizers = [self.actor.optimizer, self.critic.optimizer]
        if m.ent_coef_optimizer is not None:
            optimizers.append(m.ent_coef_optimizer)
        m._update_learning_rate(optimizers)  # SB3's lr schedule, once per train call as SB3 does
        out = [self.step(g, batch_size) for g in range(gradient_steps)]
        m._n_updates += gradient_steps
        names = ("actor_loss", "critic_loss", "ent_coef_loss", "ent_coef")
        means = {}
        for i, name in enumerate(names):
            values = [o[i] for o in out if o[i] is not None]
            if values:  # float32 values, averaged in float64 as SB3's np.mean of .item()s
                means[name] = float(np.mean(torch.stack(values).tolist()))
        return means


# --------------------------------------------------------------------------------------------
# bf16 matmuls on AMX (an experiment, off by default: it changes the numbers)
# --------------------------------------------------------------------------------------------


class _Bf16Linear(torch.autograd.Function):
    """y = x W^T + b with the product in bfloat16 (fp32 accumulation inside oneDNN, result rounded
    to bf16, bias added in fp32); the backward's two products likewise in bf16. Gradients come back
    in fp32 for fp32 Adam; none is computed for a weight that does not require one."""

    @staticmethod
    def forward(ctx, x: torch.Tensor, weight_bf16: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor):
        xb = x.to(torch.bfloat16)
        ctx.save_for_backward(xb, weight_bf16)
        return torch.add(bias, torch.mm(xb, weight_bf16.t()))

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        xb, wb = ctx.saved_tensors
        gb = grad.to(torch.bfloat16)
        grad_x = torch.mm(gb, wb).float() if ctx.needs_input_grad[0] else None
        grad_w = torch.mm(gb.t(), xb).float() if ctx.needs_input_grad[2] else None
        grad_b = grad.sum(0) if ctx.needs_input_grad[3] else None
        return grad_x, None, grad_w, grad_b


class Bf16LeanUpdate(LeanUpdate):
    """``LeanUpdate`` with the hidden layers' products in bfloat16 (AMX on CPUs that have it).

    The output layers (mean, log-std, Q), the losses, the Bellman target, Adam and the Polyak
    update stay fp32; weights are kept in fp32 and cast to bf16 at each use. NOT bitwise SB3's
    update: ``bench.bf16_comparison`` measures how far it is on a fixed buffer (after 1,000
    updates: within the spread of another torch seed) and how fast (slower than fp32 on this CPU:
    the casts cost what AMX saves). Training never uses it.
    """

    def _mlp(self, layers: torch.nn.Module, x: torch.Tensor, last_fp32: bool) -> torch.Tensor:
        """``layers(x)`` with each Linear in bf16 (the last in fp32 when ``last_fp32``)."""
        modules = list(layers)
        for i, layer in enumerate(modules):
            if isinstance(layer, torch.nn.Linear) and not (last_fp32 and i == len(modules) - 1):
                # cast at each use: torch's fused Adam updates weights without bumping their
                # version counters, so a cache could not tell a stepped weight from a stale one
                x = _Bf16Linear.apply(x, layer.weight.detach().to(torch.bfloat16), layer.weight, layer.bias)
            else:
                x = layer(x)
        return x

    def action_log_prob(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        actor = self.actor
        latent = self._mlp(actor.latent_pi, actor.features_extractor(obs.float()), last_fp32=False)
        log_std = torch.clamp(actor.log_std(latent), LOG_STD_MIN, LOG_STD_MAX)
        return _tanh_gaussian(actor.mu(latent), log_std, self.epsilon)

    def q_values(self, critic: torch.nn.Module, obs: torch.Tensor, actions: torch.Tensor) -> tuple[torch.Tensor, ...]:
        x = torch.cat([critic.features_extractor(obs), actions], dim=1)
        return tuple(self._mlp(q_net, x, last_fp32=True) for q_net in critic.q_networks)
