"""A lean SAC update on stable-baselines3's own modules: the same maths as ``SAC.train``, less Python.

``LeanUpdate(model).train(gradient_steps, batch_size)`` runs ``gradient_steps`` updates of an SB3
``SAC`` model with the model's actor, critic, critic_target, log_ent_coef, their optimizers and its
``ReplayBuffer``, so policy, buffer and checkpoint formats stay SB3's. It is the update of
``SAC.train`` (stable-baselines3 2.x, Haarnoja et al. 2018, Algorithm 1) op for op, with the same
calls to NumPy's and torch's random streams in the same order, so for the same seed and buffer the
weights after any number of updates are bitwise the same (``tests/test_agents.py``). What it leaves
out is Python around that maths, 6-11% of an update on this CPU (batch 128, [256, 256], one
thread; the rest is the maths itself; see docs/throughput.md):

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

import functools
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

    def entropy_step(self, log_prob: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        """The entropy coefficient's step from the actor's log-density (B, 1): returns the
        coefficient before the step (what this update's losses use) and its loss (None when fixed)."""
        m = self.model
        if m.ent_coef_optimizer is None or m.log_ent_coef is None:
            return m.ent_coef_tensor, None
        ent_coef = torch.exp(m.log_ent_coef.detach())
        ent_coef_loss = -(m.log_ent_coef * (log_prob + m.target_entropy).detach()).mean()
        zero_grad(m.ent_coef_optimizer)
        ent_coef_loss.backward()
        adam_step(m.ent_coef_optimizer)
        return ent_coef, ent_coef_loss

    # ------------------------------------------------------------------ the update

    def step(self, gradient_step: int, batch_size: int) -> tuple[torch.Tensor, ...]:
        """One SAC update (``SAC.train``'s loop body); returns detached (actor loss, critic loss,
        entropy-coefficient loss or None when the coefficient is fixed, entropy coefficient)."""
        m = self.model
        obs, actions, next_obs, dones, rewards = self.sample(batch_size)
        actions_pi, log_prob = self.action_log_prob(obs)
        log_prob = log_prob.reshape(-1, 1)
        ent_coef, ent_coef_loss = self.entropy_step(log_prob)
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


# --------------------------------------------------------------------------------------------
# Both critics as one batched network, the MLPs without autograd: the same numbers, fewer dispatches
# --------------------------------------------------------------------------------------------


def stacked_gemm_is_bitwise(critic: torch.nn.Module, batch_size: int) -> bool:
    """Whether this machine's BLAS gives, at ``critic``'s hidden-layer shapes and ``batch_size``, bitwise
    the same numbers from ``StackedCritics``' batched calls (``baddbmm`` over the expanded input,
    ``bmm`` for both gradients) as from the per-critic ``addmm`` / ``mm`` autograd runs: the premise of
    ``PairedUpdate``'s equality. MKL runs each matrix of a batch through the same kernel on the CPU it
    was measured on (tests/test_agents.py); a CPU where it does not gets ``LeanUpdate`` instead (the
    same numbers, slower). Probed once per shape on seeded random data."""
    linears = [m for m in critic.q_networks[0] if isinstance(m, torch.nn.Linear)][:-1]
    return _stacked_gemm_probe(int(batch_size), len(critic.q_networks),
                               tuple((m.in_features, m.out_features) for m in linears))


@functools.lru_cache(maxsize=None)
def _stacked_gemm_probe(batch: int, critics: int, layers: tuple[tuple[int, int], ...]) -> bool:
    gen = torch.Generator().manual_seed(0)
    for j, (n_in, n_out) in enumerate(layers):
        x = torch.randn(batch, n_in, generator=gen)
        h = x.expand(critics, batch, n_in) if j == 0 else torch.randn(critics, batch, n_in, generator=gen)
        w, b = torch.randn(critics, n_out, n_in, generator=gen), torch.randn(critics, n_out, generator=gen)
        g = torch.randn(critics, batch, n_out, generator=gen)
        out = torch.baddbmm(b.unsqueeze(1), h, w.transpose(1, 2))
        grad_w, grad_h = torch.bmm(g.transpose(1, 2), h), torch.bmm(g, w)
        for c in range(critics):
            if not (torch.equal(out[c], torch.addmm(b[c], h[c], w[c].t()))
                    and torch.equal(grad_w[c], g[c].t().mm(h[c])) and torch.equal(grad_h[c], g[c].mm(w[c]))):
                return False
    return True


class StackedCritics:
    """The ``n_critics`` Q-networks of an SB3 ``ContinuousCritic`` as one batched MLP.

    Each layer's weights of all critics live in one stacked tensor, (C, out, in) and (C, out),
    and the SB3 parameters are views of it (``param.data = stacked[i]``): the modules, their
    optimizer (its state is keyed by the same parameter objects), ``state_dict``, ``save`` and
    ``load`` see the same weights, and an optimizer step on the views moves the stack. A hidden
    layer of all critics is then one ``baddbmm``/``bmm`` instead of C ``addmm``/``mm`` (MKL runs each
    matrix of the batch through the same sgemm, so the values are bitwise those of the per-critic
    calls; ``tests/test_agents.py`` checks it); the output layers (out = 1, where MKL's ``addmm``
    takes another kernel than its batched gemm) stay per-critic ``addmm``.

    Shapes: B = batch, C = critics, x = (B, obs + action) the critics' input (``ContinuousCritic``'s
    ``cat([features, actions])``), hidden activations (C, B, H).
    """

    def __init__(self, critic: torch.nn.Module):
        q_nets = critic.q_networks
        linears = [[m for m in q if isinstance(m, torch.nn.Linear)] for q in q_nets]
        stacks = getattr(critic, "_stacked_layers", None)
        if stacks is None or not _are_views(stacks, linears):
            stacks = [(_restack([lin[j].weight for lin in linears]), _restack([lin[j].bias for lin in linears]))
                      for j in range(len(linears[0]))]
            critic._stacked_layers = stacks  # plain attribute: not a parameter, not in state_dict
        self.hidden, self.out = stacks[:-1], stacks[-1]
        self.tensors = [t for layer in stacks for t in layer]  # every weight once (Polyak updates)

    @staticmethod
    def supports(critic: torch.nn.Module) -> bool:
        """Whether every Q-network is Linear (ReLU Linear)* with one output, all of one shape."""
        q_nets = getattr(critic, "q_networks", None)
        if not q_nets:
            return False
        kinds = [[type(m) for m in q] for q in q_nets]
        shapes = [[tuple(p.shape) for p in q.parameters()] for q in q_nets]
        pattern = kinds[0]
        return (len(pattern) >= 3 and all(k == pattern for k in kinds) and all(s == shapes[0] for s in shapes)
                and all(k is torch.nn.Linear for k in pattern[::2]) and all(k is torch.nn.ReLU for k in pattern[1::2])
                and len(pattern) % 2 == 1 and shapes[0][-1] == (1,)
                and all(m.bias is not None for q in q_nets for m in q if isinstance(m, torch.nn.Linear)))

    def forward(self, x: torch.Tensor) -> tuple[tuple[torch.Tensor, ...], list[torch.Tensor]]:
        """The C Q-values (each (B, 1), as ``ContinuousCritic.forward``) and the hidden activations
        [(C, B, H), ...] the backward passes need. Run it under ``torch.no_grad``."""
        h = x.expand(len(self.out[0]), *x.shape)
        acts = []
        for weight, bias in self.hidden:  # Linear then ReLU: addmm's bias-then-gemm, relu in place
            h = torch.baddbmm(bias.unsqueeze(1), h, weight.transpose(1, 2)).relu_()
            acts.append(h)
        weight, bias = self.out
        return tuple(torch.addmm(bias[i], h[i], weight[i].t()) for i in range(len(weight))), acts

    def _backward(self, grad_q: torch.Tensor, acts: list[torch.Tensor], x: torch.Tensor | None):
        """Backpropagate dL/dq (C, B, 1) with the kernels torch's autograd runs for
        ``addmm`` and ``relu`` (``mm_mat1_backward``, ``mm_mat2_backward``, ``threshold_backward``),
        batched over the critics. With ``x`` given: the weight and bias gradients, stored in the
        parameters' ``.grad``; else the gradient of the input, (C, B, in) one per critic."""
        g = grad_q
        layers = [*self.hidden, self.out]
        inputs = [x.expand(len(g), *x.shape) if x is not None else None, *acts]
        for j in range(len(layers) - 1, -1, -1):
            weight, bias = layers[j]
            if x is not None:  # dL/dW = g^T h_in (autograd: grad.t().mm(mat1)), dL/db = sum over the batch
                _set_grads(weight, torch.bmm(g.transpose(1, 2), inputs[j]))
                _set_grads(bias, g.sum(1))
            if j == 0 and x is not None:
                return None
            g = torch.bmm(g, weight)  # dL/dh_in = g W (autograd: grad.mm(mat2.t()))
            if j > 0:
                g = torch.ops.aten.threshold_backward(g, acts[j - 1], 0)
        return g

    def backward_weights(self, grad_q: torch.Tensor, x: torch.Tensor, acts: list[torch.Tensor]) -> None:
        """The critic loss's gradients of every weight and bias, set as the parameters' ``.grad``."""
        self._backward(grad_q, acts, x)

    def backward_input(self, grad_q: torch.Tensor, acts: list[torch.Tensor]) -> torch.Tensor:
        """dL/dx (B, in) summed over the critics, as autograd accumulates the shared input's gradient."""
        g = self._backward(grad_q, acts, None)
        total = g[0]
        for i in range(1, len(g)):
            total = total + g[i]
        return total


def _is_relu_mlp(layers: torch.nn.Module) -> bool:
    """Whether ``layers`` is a Sequential of (Linear with bias, ReLU) pairs."""
    kinds = [type(m) for m in layers] if isinstance(layers, torch.nn.Sequential) else []
    return (len(kinds) >= 2 and len(kinds) % 2 == 0 and all(k is torch.nn.Linear for k in kinds[::2])
            and all(k is torch.nn.ReLU for k in kinds[1::2]) and all(m.bias is not None for m in layers[::2]))


def _restack(params: list[torch.nn.Parameter]) -> torch.Tensor:
    """One (C, ...) tensor holding ``params``' values; each parameter becomes a view of it."""
    stacked = torch.stack([p.detach() for p in params])
    for i, p in enumerate(params):
        p.data = stacked[i]
    stacked._param_views = params  # the parameters whose storage this is
    return stacked


def _are_views(stacks: list, linears: list) -> bool:
    """Whether ``stacks`` still hold ``linears``' weights (nothing re-allocated a parameter since)."""
    for j, (weight, bias) in enumerate(stacks):
        for i, lin in enumerate(linears):
            if j >= len(lin) or lin[j].weight.data_ptr() != weight[i].data_ptr() \
                    or lin[j].bias.data_ptr() != bias[i].data_ptr():
                return False
    return len(stacks) == len(linears[0])


def _set_grads(stacked: torch.Tensor, grad: torch.Tensor) -> None:
    """Give each parameter view of ``stacked`` its slice of ``grad`` (C, ...) as ``.grad``."""
    for i, p in enumerate(stacked._param_views):
        p.grad = grad[i]


class PairedUpdate(LeanUpdate):
    """``LeanUpdate`` with both critics as one batched network (``StackedCritics``) and the MLPs'
    passes written out: bitwise the same update (so SB3's), fewer dispatches.

    The actor's and the critics' layers run without autograd, with the kernels autograd runs for
    ``addmm`` and ``relu`` (batched over the critics; the actor on obs and next_obs as one batch of
    2B rows, whose rows MKL computes as in two calls). The losses' gradients of the Q-values are
    written out as autograd's backward formulas compute them (``mse_loss_backward``; the
    minimum's and the mean's, which give exactly -1/B). Autograd keeps the tanh-Gaussian head, on
    the actor's mean and log-std as leaves: the actor loss's dL/d(mean), dL/d(log-std) come from
    one pass over it whose roots are the loss and the actor's action, the latter with the critics'
    part of dL/d(action), which autograd adds at the same node to the same terms as SB3's single
    backward does. So the actor's backward never touches the critics' weights (SB3
    computes their gradients there and discards them), and no autograd graph spans the MLPs.

    What it saves is dispatch and autograd bookkeeping, not arithmetic: on this CPU the update's
    matrix products alone (``bench.GemmOnly``) cost about half of LeanUpdate's time
    (``results/benchmarks/study2_throughput.md``).
    """

    def __init__(self, model: Any):
        super().__init__(model)
        if not (StackedCritics.supports(self.critic) and StackedCritics.supports(self.critic_target)
                and _is_relu_mlp(self.actor.latent_pi)):
            raise ValueError("PairedUpdate needs critics of Linear (ReLU Linear)* layers with one output "
                             "each and an actor trunk of (Linear ReLU)* layers")
        self.critics = StackedCritics(self.critic)
        self.targets = StackedCritics(self.critic_target)
        self.trunk = [m for m in self.actor.latent_pi if isinstance(m, torch.nn.Linear)]

    @staticmethod
    def supports(model: Any) -> bool:
        return LeanUpdate.supports(model) and StackedCritics.supports(model.critic) \
            and StackedCritics.supports(model.critic_target) and _is_relu_mlp(model.actor.latent_pi) \
            and stacked_gemm_is_bitwise(model.critic, model.batch_size)

    # ------------------------------------------------------------------ the actor without autograd

    def actor_forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, list[torch.Tensor]]:
        """``Actor``'s mean (B, A) and unclamped log-std (B, A) from ``obs`` (B, O), and the trunk's
        activations [(B, H), ...] (its input first) for ``actor_backward``. Run it under no_grad."""
        h, acts = obs, [obs]
        for layer in self.trunk:
            h = torch.addmm(layer.bias, h, layer.weight.t()).relu_()
            acts.append(h)
        mu, log_std = self.actor.mu, self.actor.log_std
        return torch.addmm(mu.bias, h, mu.weight.t()), torch.addmm(log_std.bias, h, log_std.weight.t()), acts

    def actor_backward(self, grad_mean: torch.Tensor, grad_log_std: torch.Tensor, acts: list[torch.Tensor]) -> None:
        """The actor loss's gradients of the actor's weights from dL/d(mean) and dL/d(log-std)
        (B, A), with autograd's kernels for addmm and relu, set as the parameters' ``.grad``."""
        mu, log_std = self.actor.mu, self.actor.log_std
        h = acts[-1]
        for layer, g in ((mu, grad_mean), (log_std, grad_log_std)):
            layer.weight.grad, layer.bias.grad = g.t().mm(h), g.sum(0)
        g = grad_mean.mm(mu.weight) + grad_log_std.mm(log_std.weight)  # the trunk output's two uses
        for j in range(len(self.trunk) - 1, -1, -1):
            g = torch.ops.aten.threshold_backward(g, acts[j + 1], 0)
            layer = self.trunk[j]
            layer.weight.grad, layer.bias.grad = g.t().mm(acts[j]), g.sum(0)
            if j:
                g = g.mm(layer.weight)

    def action_head(self, mean: torch.Tensor, log_std: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``Actor.action_log_prob`` past the trunk: the clamp and the tanh-Gaussian sample."""
        return _tanh_gaussian(mean, torch.clamp(log_std, LOG_STD_MIN, LOG_STD_MAX), self.epsilon)

    def polyak(self) -> None:
        """SB3's Polyak update over the stacked tensors (the same elementwise maths, fewer tensors)."""
        tau = self.model.tau
        with torch.no_grad():
            torch._foreach_mul_(self.targets.tensors, 1 - tau)
            torch._foreach_add_(self.targets.tensors, self.critics.tensors, alpha=tau)

    def step(self, gradient_step: int, batch_size: int) -> tuple[torch.Tensor, ...]:
        m = self.model
        obs, actions, next_obs, dones, rewards = self.sample(batch_size)
        obs, next_obs = obs.float(), next_obs.float()  # SB3's preprocess_obs (Box: .float())
        n = len(obs)
        with torch.no_grad():  # the actor on obs and next_obs as one batch (its rows are computed
            # as in two calls, bitwise): its weights do not change before the actor's step
            means, log_stds, actor_acts = self.actor_forward(torch.cat([obs, next_obs]))
        actor_acts = [a[:n] for a in actor_acts]
        mean, log_std = means[:n].detach().requires_grad_(), log_stds[:n].detach().requires_grad_()
        actions_pi, log_prob = self.action_head(mean, log_std)
        log_prob = log_prob.reshape(-1, 1)
        ent_coef, ent_coef_loss = self.entropy_step(log_prob)
        with torch.no_grad():  # soft Bellman target (SAC Eq. 3 with the clipped double-Q minimum)
            next_actions, next_log_prob = self.action_head(means[n:], log_stds[n:])  # SB3's second draw
            next_q = torch.cat(self.targets.forward(torch.cat([next_obs, next_actions], dim=1))[0], dim=1)
            next_q, _ = torch.min(next_q, dim=1, keepdim=True)
            next_q = next_q - ent_coef * next_log_prob.reshape(-1, 1)
            target_q = rewards + (1 - dones) * m.gamma * next_q
            x = torch.cat([obs, actions], dim=1)
            current_q, acts = self.critics.forward(x)
            critic_loss = 0.5 * sum(F.mse_loss(q, target_q) for q in current_q)  # SB3's loss (logged)
            # its gradient of each Q-value as autograd computes it: mse_loss_backward's
            # (2 / B) (q - target) times the 0.5 that reaches each term
            grad_q = (torch.stack(current_q) - target_q).mul_(2.0 / n).mul_(0.5)  # (C, B, 1)
        zero_grad(self.critic.optimizer)
        self.critics.backward_weights(grad_q, x, acts)
        adam_step(self.critic.optimizer)
        with torch.no_grad():
            q_pi, acts = self.critics.forward(torch.cat([obs, actions_pi.detach()], dim=1))
            min_q_pi, argmin = torch.min(torch.cat(q_pi, dim=1), dim=1, keepdim=True)
            # dL/dq of the actor loss mean(ent_coef log_prob - min q) as autograd computes it:
            # -1/B (exact) at each row's minimum (min's backward scatters there), 0 elsewhere
            grad_q_pi = torch.zeros(n, len(q_pi)).scatter_(1, argmin, -1.0 / n).t().unsqueeze(-1)
        actor_loss = (ent_coef * log_prob - min_q_pi).mean()
        grad_action = self.critics.backward_input(grad_q_pi, acts)[:, obs.shape[1]:]
        grad_mean, grad_log_std = torch.autograd.grad([actor_loss, actions_pi], [mean, log_std], [None, grad_action])
        zero_grad(self.actor.optimizer)
        self.actor_backward(grad_mean, grad_log_std, actor_acts)
        adam_step(self.actor.optimizer)
        if gradient_step % m.target_update_interval == 0:  # SB3 counts within one train call
            self.polyak()
        ent_loss = ent_coef_loss.detach() if ent_coef_loss is not None else None
        return actor_loss.detach(), critic_loss.detach(), ent_loss, ent_coef.detach().reshape(())
