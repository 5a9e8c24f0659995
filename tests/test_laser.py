"""Tests of laser_lib.laser on a synthetic task whose true latent action space is 2-D.

Synthetic data (seeded): s_r ~ N(0, I_8); task coordinates c ~ U(-1, 1)^2; the action
a = A(s_r) c + 0.01 noise in R^7 with a state-dependent embedding A(s_r) = A0 + sum_k s_r[k] A_k
(A0 ~ N(0, 1), A_k ~ N(0, 0.3^2)), so the 2-D plane the actions lie in moves with s_r; and
s_r' = s_r + B c + 0.01 noise. A state-conditioned decoder needs only the 2 coordinates; an
unconditioned one must cover the union of planes (7-D) with 4 latents. The actions are not in
[-1, 1], so every model here gets the action box BOX that encloses them (the bounded decoder
refuses data outside its box).
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch

from laser_lib.data import TransitionDataset
from laser_lib.laser import FORMAT, VARIANTS, Laser, LaserConfig, VariantSpec

torch.set_num_threads(1)

D_R, D_A, LATENT = 8, 7, 4
# Learning setup for the synthetic task (not the thresholds): narrower nets and a larger step
# than LaserConfig's defaults so that 50 epochs on 20k rows converge in seconds on one core.
FIT = dict(latent_dim=LATENT, hidden_sizes=(128, 128), learning_rate=2e-3, epochs=50,
           batch_size=256, progress=False, seed=0)
# Action box of the synthetic task: |a_i| <= sum_j |A(s_r)_ij| + noise is unbounded in s_r, so the
# box is set from the data (both splits, 5% wider) rather than from a formula.
BOX: dict[str, np.ndarray] = {}


def model(variant: str = "CDVAE", **changes) -> Laser:
    """A Laser on the synthetic task (needs the ``data`` fixture to have set BOX)."""
    return Laser(LaserConfig(**dict(FIT, variant=variant, **changes)), D_A, D_R,
                 action_low=BOX["low"], action_high=BOX["high"])


def synthetic(n: int, rng: np.random.Generator, params: dict) -> TransitionDataset:
    """n transitions of the synthetic task described in the module docstring."""
    s = rng.standard_normal((n, D_R))
    c = rng.uniform(-1.0, 1.0, (n, 2))
    embed = params["A0"][None] + np.einsum("nk,kij->nij", s, params["Ak"])  # (n, 7, 2)
    a = np.einsum("nij,nj->ni", embed, c) + 0.01 * rng.standard_normal((n, D_A))
    s_next = s + c @ params["B"].T + 0.01 * rng.standard_normal((n, D_R))
    return TransitionDataset(robot_state=s, action=a, next_robot_state=s_next,
                             metadata={"task": "synthetic", "source": "synthetic", "seed": 0})


@pytest.fixture(scope="session")
def data() -> dict[str, TransitionDataset]:
    rng = np.random.default_rng(0)
    params = {"A0": rng.standard_normal((D_A, 2)), "Ak": 0.3 * rng.standard_normal((D_R, D_A, 2)),
              "B": 0.7 * rng.standard_normal((D_R, 2))}
    out = {"train": synthetic(20_000, rng, params), "test": synthetic(5_000, rng, params)}
    reach = 1.05 * np.abs(np.concatenate([out["train"].action, out["test"].action])).max(0)
    BOX.update(low=-reach, high=reach)
    return out


@pytest.fixture(scope="session")
def fitted(data) -> dict[str, Laser]:
    """CDVAE (LASER) and DVAE (no state conditioning) fitted once with the same setup."""
    models = {}
    for variant in ("CDVAE", "DVAE"):
        models[variant] = model(variant)
        models[variant].history = models[variant].fit(data["train"])
    return models


# ------------------------------------------------------------------------------ the table
def test_variant_table_matches_paper():
    assert set(VARIANTS) == {"CDVAE", "CDAE", "CVAE", "CAE", "DVAE", "DAE", "VAE", "AE"}
    for name, spec in VARIANTS.items():
        assert spec == VariantSpec(name.startswith("C"), "D" in name, name.endswith("VAE"))
        assert spec.default_betas == (1.0, 1.0 if "D" in name else 0.0,
                                      0.01 if name.endswith("VAE") else 0.0)
    assert LaserConfig(variant="CAE", beta_kl=0.5).betas == (1.0, 0.0, 0.5)


def test_docs_table_matches_variants():
    doc = (Path(__file__).parents[1] / "docs" / "laser_variants.md").read_text()
    rows = {}
    for line in doc.splitlines():
        cells = [c.strip().strip("`*") for c in line.strip().strip("|").split("|")]
        if cells and cells[0] in VARIANTS:
            rows[cells[0]] = cells[1:7]
    assert set(rows) == set(VARIANTS)
    yes = {"yes": True, "no": False}
    for name, cells in rows.items():
        spec = VARIANTS[name]
        assert [yes[c] for c in cells[:3]] == [spec.conditioned, spec.dynamics, spec.variational]
        assert tuple(float(c) for c in cells[3:6]) == spec.default_betas


# ------------------------------------------------------------------------------ learning
def test_history_has_one_row_per_epoch_and_split(fitted):
    h = fitted["CDVAE"].history
    assert list(h.columns) == ["epoch", "split", "loss", "rec", "dyn", "kl", "r2"]
    assert len(h) == 2 * FIT["epochs"] and set(h["split"]) == {"train", "val"}
    assert np.isfinite(h[["loss", "rec", "dyn", "kl", "r2"]].to_numpy()).all()
    first, last = h[h.split == "val"].iloc[0], h[h.split == "val"].iloc[-1]
    assert last["loss"] < first["loss"]


def test_cdvae_reconstructs_heldout_actions(fitted, data):  # (a)
    r2 = fitted["CDVAE"].reconstruction_r2(data["test"])
    print(f"CDVAE held-out reconstruction R^2 = {r2:.4f}")
    assert r2 >= 0.95


def test_cdvae_leaves_a_latent_dim_inactive(fitted, data):  # (b)
    act = fitted["CDVAE"].latent_activity(data["test"])
    print(act.to_string())
    assert list(act.columns) == ["dim", "mean_kl", "mu_var", "mu_mean", "active"]
    assert act["mean_kl"].min() < 0.05 * act["mean_kl"].max()
    assert not act["active"].all() and act["active"].sum() >= 2  # the true latent is 2-D


def test_unconditioned_variant_reconstructs_worse(fitted, data):  # (c)
    r2_c = fitted["CDVAE"].reconstruction_r2(data["test"])
    r2_no_c = fitted["DVAE"].reconstruction_r2(data["test"])
    print(f"held-out R^2: CDVAE {r2_c:.4f}, DVAE {r2_no_c:.4f}, gap {r2_c - r2_no_c:.4f}")
    # A gap of 0.05 R^2 and 5x the unexplained variance: no C cannot follow the moving plane.
    assert r2_c - r2_no_c >= 0.05
    assert 1.0 - r2_no_c >= 5.0 * (1.0 - r2_c)


def test_dynamics_loss_trains_transition(fitted, data):  # (d)
    test = data["test"]
    mu, _ = fitted["CDVAE"].encode(test.action, test.robot_state)
    pred = fitted["CDVAE"].predict_next_robot_state(test.robot_state, mu)
    mse = ((pred - test.next_robot_state) ** 2).sum(1).mean()
    total_var = test.next_robot_state.var(0).sum()
    copy_mse = ((test.robot_state - test.next_robot_state) ** 2).sum(1).mean()
    print(f"transition MSE {mse:.4f}, s_r' = s_r baseline {copy_mse:.4f}, "
          f"total var {total_var:.3f}")
    assert copy_mse > 0.1 * total_var  # the threshold is not met by ignoring z
    assert mse < 0.1 * total_var


def test_save_load_round_trip(fitted, data, tmp_path):  # (e)
    model, test = fitted["CDVAE"], data["test"]
    path = model.save(tmp_path / "laser.pt")
    loaded = Laser.load(path, expected_task="synthetic")
    mu, std = model.encode(test.action, test.robot_state)
    assert np.array_equal(loaded.decode(test.robot_state, mu), model.decode(test.robot_state, mu))
    mu2, std2 = loaded.encode(test.action, test.robot_state)
    assert np.array_equal(mu, mu2) and np.array_equal(std, std2)
    assert loaded.task == "synthetic" and loaded.config == model.config
    assert (loaded.latent_dim, loaded.action_dim, loaded.robot_state_dim) == (LATENT, D_A, D_R)


def test_same_seed_same_history(data):  # (f)
    small = data["train"].subset(np.arange(2_000))
    histories = [model(epochs=2, hidden_sizes=(32, 32), seed=s).fit(small) for s in (3, 3, 4)]
    pd.testing.assert_frame_equal(histories[0], histories[1])
    assert not histories[0]["loss"].equals(histories[2]["loss"])


def test_loss_terms_follow_eq4(data):
    """Recompute Eqs. 1-4 by hand on one batch (normalised units, sum over dims, batch mean)."""
    model_ = model(hidden_sizes=(16,), beta_rec=2.0, beta_dyn=3.0, beta_kl=0.5)
    model_.fit_normalisers(data["train"])
    batch = data["train"].subset(np.arange(64))
    s, a, s1 = (torch.as_tensor(x) for x in (batch.robot_state, batch.action,
                                             batch.next_robot_state))
    terms = model_.loss_terms(s, a, s1, generator=torch.Generator().manual_seed(5))
    m = model_
    with torch.no_grad():
        s_n = (s - m.state_mean) / m.state_std
        a_n = (a - m.action_mean) / m.action_std
        mu, log_std = m.encoder(torch.cat([a_n, s_n], 1)).chunk(2, 1)
        z = mu + log_std.exp() * torch.randn(mu.shape, generator=torch.Generator().manual_seed(5))
        # bounded decoder: squashed into the box in action units, then standardised for Eq. 1
        a_hat = torch.as_tensor(BOX["high"], dtype=torch.float32) * torch.tanh(m.decoder(torch.cat([s_n, z], 1)))
        rec = (((a - a_hat) / m.action_std) ** 2).sum(1).mean()
        s1_n = (s1 - m.state_mean) / m.state_std
        dyn = ((s1_n - s_n - m.transition(torch.cat([s_n, z], 1))) ** 2).sum(1).mean()
        kl_dims = (0.5 * (mu ** 2 + log_std.exp() ** 2 - 1) - log_std).mean(0)
    for name, want in (("rec", rec), ("dyn", dyn), ("kl", kl_dims.sum()), ("kl_dims", kl_dims)):
        assert torch.allclose(terms[name], want, rtol=1e-5), name
    assert torch.allclose(terms["loss"], 2 * rec + 3 * dyn + 0.5 * kl_dims.sum(), rtol=1e-5)


def test_variant_without_d_does_not_train_transition(data):
    model_ = model("CVAE", epochs=1, hidden_sizes=(16,))
    before = [p.detach().clone() for p in model_.transition.parameters()]
    history = model_.fit(data["train"].subset(np.arange(1024)))
    assert all(torch.equal(b, p) for b, p in zip(before, model_.transition.parameters()))
    assert (history["dyn"] > 0).all()  # logged although weighted 0


# ------------------------------------------------------------------------------ bad input
def _small(data, **changes) -> dict[str, np.ndarray]:
    d = {k: v[:64].copy() for k, v in data["train"].arrays().items()}
    d.update(changes)
    return d


def test_bad_inputs_raise_naming_the_problem(fitted, data, tmp_path):  # (g)
    tiny = LaserConfig(**dict(FIT, epochs=1, hidden_sizes=(8,)))
    model = Laser(tiny, D_A, D_R, action_low=BOX["low"], action_high=BOX["high"])
    with pytest.raises(ValueError, match=r"action_dim mismatch: model expects 7, data has 6"):
        model.fit(_small(data, action=np.zeros((64, 6))))
    with pytest.raises(ValueError, match=r"robot_state_dim mismatch: model expects 8, data has 9"):
        model.fit(_small(data, robot_state=np.zeros((64, 9)), next_robot_state=np.zeros((64, 9))))
    bad = _small(data)
    bad["robot_state"][5, 2] = np.nan
    with pytest.raises(ValueError, match=r"robot_state: 1 non-finite .* row 5"):
        model.fit(bad)
    with pytest.raises(ValueError, match=r"unknown variant 'LASER'; valid: \['CDVAE'"):
        LaserConfig(variant="LASER")
    path = fitted["CDVAE"].save(tmp_path / "synthetic.pt")
    with pytest.raises(ValueError, match=r"task 'synthetic', expected task 'Door'"):
        Laser.load(path, expected_task="Door")
    with pytest.raises(ValueError, match=r"z: expected shape \(N, 4\) or \(4,\), got \(3, 5\)"):
        fitted["CDVAE"].decode(np.zeros((3, D_R)), np.zeros((3, 5)))
    with pytest.raises(ValueError, match=r"model is for 'Wipe', data is 'synthetic'"):
        Laser(tiny, D_A, D_R, task="Wipe", action_low=BOX["low"], action_high=BOX["high"]).fit(
            data["train"].subset(np.arange(64)))
    with pytest.raises(ValueError, match=r"action: \d+ rows outside the action box .* first row \d+"):
        Laser(tiny, D_A, D_R).fit(data["train"].subset(np.arange(64)))  # default box [-1, 1]
    with pytest.raises(ValueError, match=r"action_low < action_high"):
        Laser(tiny, D_A, D_R, action_low=1.0, action_high=-1.0)
    with pytest.raises(ValueError, match=r"decoder_output must be one of"):
        LaserConfig(decoder_output="sigmoid")


def test_load_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.pt"):
        Laser.load(tmp_path / "missing.pt")
    torch.save({"format": "laser-model/0"}, tmp_path / "old.pt")
    with pytest.raises(ValueError, match=r"format 'laser-model/0' is not 'laser-model/2'"):
        Laser.load(tmp_path / "old.pt")
    torch.save({"format": FORMAT, "config": {}}, tmp_path / "partial.pt")
    with pytest.raises(ValueError, match=r"lacks keys \['action_dim'"):
        Laser.load(tmp_path / "partial.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match=r"not a readable LASER checkpoint \(corrupt, or not written by Laser.save") as err:
        Laser.load(tmp_path / "junk.pt")
    assert "weights_only" not in str(err.value)  # torch's advice to unpickle anything is not repeated


def test_a_corrupt_laser_is_refused_before_the_run_writes_anything(tmp_path):
    from laser_lib.agents import TrainConfig, train

    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    cfg = TrainConfig(task="door", run_dir=str(tmp_path / "run"), action_space="laser", laser_path=str(tmp_path / "junk.pt"),
                      total_steps=10, n_envs=1, vec_env="dummy")
    with pytest.raises(ValueError, match="not a readable LASER checkpoint"):
        train(cfg)
    assert not (tmp_path / "run").exists()


def test_non_finite_loss_raises_floating_point_error(data):
    model_ = model(epochs=1, hidden_sizes=(8,))
    with torch.no_grad():  # tanh(inf) is finite: a NaN weight makes the decoder's output NaN
        model_.decoder[-1].bias.fill_(float("nan"))
    with pytest.raises(FloatingPointError, match=r"non-finite rec loss .* at epoch 1"):
        model_.fit(data["train"].subset(np.arange(256)))


# ------------------------------------------------------------------------------ API
def test_decode_torch_is_differentiable(fitted, data):  # (h)
    model, test = fitted["CDVAE"], data["test"]
    s = torch.as_tensor(test.robot_state[:32])
    z = torch.zeros(32, LATENT, requires_grad=True)
    model.zero_grad()
    a_hat = model.decode_torch(s, z)
    assert a_hat.shape == (32, D_A) and a_hat.requires_grad
    expected = model.decode(test.robot_state[:32], np.zeros((32, LATENT)))
    np.testing.assert_allclose(a_hat.detach().numpy(), expected, rtol=1e-6, atol=1e-6)
    a_hat.pow(2).sum().backward()
    grads = [p.grad for p in model.decoder.parameters()]
    assert all(g is not None and g.abs().sum() > 0 for g in grads)
    assert z.grad is not None and z.grad.abs().sum() > 0
    model.zero_grad()


def test_single_rows_give_1d_arrays(fitted, data):  # (i)
    model, test = fitted["CDVAE"], data["test"]
    mu, std = model.encode(test.action[0], test.robot_state[0])
    assert mu.shape == (LATENT,) and std.shape == (LATENT,) and mu.dtype == np.float32
    a_hat = model.decode(test.robot_state[0], mu)
    assert a_hat.shape == (D_A,) and a_hat.dtype == np.float32
    assert model.predict_next_robot_state(test.robot_state[0], mu).shape == (D_R,)
    batch_mu, _ = model.encode(test.action[:1], test.robot_state[:1])
    assert np.allclose(batch_mu[0], mu, atol=1e-6)


def test_unconditioned_variant_ignores_robot_state(fitted, data):
    model, test = fitted["DVAE"], data["test"]
    z = np.random.default_rng(1).standard_normal((5, LATENT)).astype(np.float32)
    assert np.array_equal(model.decode(None, z), model.decode(test.robot_state[:5], z))
    assert np.array_equal(model.encode(test.action[:5], None)[0],
                          model.encode(test.action[:5], test.robot_state[:5])[0])


def test_autoencoder_variant_is_deterministic(data):
    model_ = model("CDAE", epochs=1, hidden_sizes=(16,))
    model_.fit(data["train"].subset(np.arange(512)))
    _, std = model_.encode(data["test"].action[:10], data["test"].robot_state[:10])
    assert np.all(std == 0)
    act = model_.latent_activity(data["test"].subset(np.arange(500)))
    assert act["mean_kl"].isna().all() and act["active"].any()


# ------------------------------------------------------------------------------ bounded decoder
def test_tanh_decoder_cannot_leave_the_action_box(data):
    """Whatever z and weights, a_hat stays in the box; the unbounded "linear" output does not."""
    z = 1e3 * np.random.default_rng(2).standard_normal((256, LATENT)).astype(np.float32)
    s = data["test"].robot_state[:256]
    outside = {}
    for output in ("tanh", "linear"):
        m = model(hidden_sizes=(16,), decoder_output=output)
        m.fit_normalisers(data["train"])
        with torch.no_grad():
            for layer in m.decoder[::2]:
                layer.weight.mul_(50.0)  # a decoder driven far from its data, as by a bad actor loss
        a_hat = m.decode(s, z)
        outside[output] = np.mean((a_hat < BOX["low"]) | (a_hat > BOX["high"]))
    assert outside["tanh"] == 0.0
    assert outside["linear"] > 0.5  # the same weights without the squash leave the box


def test_the_action_std_floor_is_a_fraction_of_each_entrys_half_width(data):
    """fit_normalisers(action_std_floor=f): an action entry whose data is near-constant gets std f x
    its half-width (Eq. 1's weight at most 1/f^2); the spread entries and the state normaliser keep the
    data's; f = 0 is the plain fit, bit for bit; f outside [0, 1) is refused."""
    rows = {k: v.copy() for k, v in data["train"].subset(np.arange(2000)).arrays().items()}
    rows["action"][:, 1] = BOX["high"][1] - 1e-6 * np.arange(len(rows["action"])) / len(rows["action"])
    plain, floored, zero = model(), model(), model()
    plain.fit_normalisers(rows)
    zero.fit_normalisers(rows, action_std_floor=0.0)
    floored.fit_normalisers(rows, action_std_floor=0.1)
    half = (BOX["high"] - BOX["low"]) / 2
    assert plain.action_std[1].item() == pytest.approx(1e-3)  # laser.STD_FLOOR
    assert floored.action_std[1].item() == pytest.approx(0.1 * half[1], rel=1e-6)
    others = [j for j in range(D_A) if j != 1]
    assert torch.equal(floored.action_std[others], plain.action_std[others])
    assert torch.equal(floored.state_std, plain.state_std)
    assert all(torch.equal(getattr(zero, b), getattr(plain, b)) for b in ("action_std", "action_mean", "state_std"))
    for bad in (1.0, -0.01):
        with pytest.raises(ValueError, match="action_std_floor"):
            plain.fit_normalisers(rows, action_std_floor=bad)


def test_refit_normalisers_keeps_what_the_model_computes(fitted, data):
    """New data with other mean/std: the buffers change, mu / sigma / a_hat / s_r' do not."""
    test = data["test"].subset(np.arange(500))
    for variant, output in (("CDVAE", "tanh"), ("CDVAE", "linear"), ("DVAE", "tanh")):
        if output == "tanh":  # trained weights
            m = copy.deepcopy(fitted[variant])
        else:  # the format-1 output layer, untrained
            m = model(variant, hidden_sizes=(32, 32), decoder_output=output)
            m.fit_normalisers(data["train"])
        mu, std = m.encode(test.action, test.robot_state)
        before = (mu, std, m.decode(test.robot_state, mu), m.predict_next_robot_state(test.robot_state, mu))
        shifted = {k: v.copy() for k, v in test.arrays().items()}
        for key in ("robot_state", "next_robot_state"):  # both share the s_r normaliser
            shifted[key] = 0.3 * shifted[key] + 2.0
        shifted["action"] = 0.5 * shifted["action"] + 0.1 * BOX["high"]
        means = (m.action_mean.clone(), m.state_std.clone())
        m.refit_normalisers(shifted)
        assert not torch.allclose(means[0], m.action_mean) and not torch.allclose(means[1], m.state_std)
        after = (*m.encode(test.action, test.robot_state), m.decode(test.robot_state, mu),
                 m.predict_next_robot_state(test.robot_state, mu))
        for name, b, a in zip(("mu", "sigma", "a_hat", "s_r'"), before, after):
            np.testing.assert_allclose(a, b, rtol=1e-3, atol=1e-4, err_msg=f"{variant} {output}: {name}")


def test_format_1_checkpoint_loads_with_its_unbounded_decoder(data, tmp_path):
    """Checkpoints written before the bounded decoder decode as they did (legacy results)."""
    m = model(hidden_sizes=(16,), decoder_output="linear")
    m.fit_normalisers(data["train"])
    ckpt = torch.load(m.save(tmp_path / "new.pt"), weights_only=True)
    config = {k: v for k, v in ckpt["config"].items() if k != "decoder_output"}
    state = {k: v for k, v in ckpt["state_dict"].items() if k not in ("action_low", "action_high")}
    torch.save(dict(ckpt, format="laser-model/1", config=config, state_dict=state), tmp_path / "old.pt")
    old = Laser.load(tmp_path / "old.pt")
    z = np.random.default_rng(3).standard_normal((20, LATENT)).astype(np.float32)
    assert old.config.decoder_output == "linear"
    np.testing.assert_array_equal(old.decode(data["test"].robot_state[:20], z),
                                  m.decode(data["test"].robot_state[:20], z))
