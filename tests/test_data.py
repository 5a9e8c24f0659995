"""Tests of laser_lib.data.TransitionDataset: validation, the .npz format, splitting."""

from __future__ import annotations

import json

import numpy as np
import pytest

from laser_lib.data import FORMAT, TransitionDataset

META = {"task": "Door", "source": "synthetic", "seed": 7, "note": "extra keys are kept"}


def arrays(n: int = 40, episodes: int = 8, seed: int = 0) -> dict[str, np.ndarray]:
    """All fields, n rows in `episodes` consecutive episodes (d_r = 5, d_a = 3, d_o = 6)."""
    rng = np.random.default_rng(seed)
    episode = np.repeat(np.arange(episodes), n // episodes)
    return {"robot_state": rng.standard_normal((n, 5)), "action": rng.standard_normal((n, 3)),
            "next_robot_state": rng.standard_normal((n, 5)), "obs": rng.standard_normal((n, 6)),
            "next_obs": rng.standard_normal((n, 6)), "reward": rng.standard_normal(n),
            "done": np.diff(episode, append=episodes) != 0, "episode": episode}


def test_construction_casts_dtypes_and_reports_dims():
    ds = TransitionDataset.from_dict(arrays(), metadata=META)
    assert len(ds) == 40 and ds.robot_state_dim == 5 and ds.action_dim == 3
    assert ds.robot_state.dtype == np.float32 and ds.reward.dtype == np.float32
    assert ds.done.dtype == np.bool_ and ds.episode.dtype == np.int64


def test_save_load_round_trip(tmp_path):
    ds = TransitionDataset.from_dict(arrays(), metadata=META)
    path = ds.save(tmp_path / "sub" / "door")
    assert path.name == "door.npz" and path.is_file()
    loaded = TransitionDataset.load(path)
    assert loaded == ds and loaded.metadata == META
    minimal = TransitionDataset.from_dict({k: arrays()[k] for k in
                                           ("robot_state", "action", "next_robot_state")})
    again = TransitionDataset.load(minimal.save(tmp_path / "minimal.npz"))
    assert again == minimal and again.obs is None and again.episode is None


def test_file_holds_format_and_json_metadata(tmp_path):
    path = TransitionDataset.from_dict(arrays(), metadata=META).save(tmp_path / "d.npz")
    with np.load(path, allow_pickle=False) as npz:
        assert str(npz["__format__"]) == FORMAT == "laser-transitions/1"
        assert json.loads(str(npz["__metadata__"])) == META


@pytest.mark.parametrize("name,value,row", [("robot_state", np.nan, 3), ("action", np.inf, 0),
                                            ("next_obs", -np.inf, 39), ("reward", np.nan, 11)])
def test_non_finite_values_raise_naming_field(name, value, row):
    d = arrays()
    d[name] = d[name].copy()
    d[name][row] = value  # a whole row: all its entries are bad
    count = 1 if d[name].ndim == 1 else d[name].shape[1]
    with pytest.raises(ValueError, match=rf"^{name}: {count} non-finite .* first in row {row}$"):
        TransitionDataset.from_dict(d, metadata=META)


def test_mismatched_rows_raise():
    d = arrays()
    d["action"] = d["action"][:-1]
    with pytest.raises(ValueError, match=r"action: has 39 rows, robot_state has 40"):
        TransitionDataset.from_dict(d, metadata=META)


def test_shape_errors_raise():
    d = arrays()
    with pytest.raises(ValueError, match=r"action: expected shape \(N, d\), got \(40,\)"):
        TransitionDataset.from_dict({**d, "action": d["action"][:, 0]}, metadata=META)
    with pytest.raises(ValueError, match=r"next_robot_state: dim 4 != robot_state dim 5"):
        TransitionDataset.from_dict({**d, "next_robot_state": d["next_robot_state"][:, :4]},
                                    metadata=META)
    with pytest.raises(ValueError, match=r"done: values must be 0/1"):
        TransitionDataset.from_dict({**d, "done": np.full(40, 2)}, metadata=META)


def test_unknown_and_missing_dict_keys_raise():
    with pytest.raises(ValueError, match=r"unknown keys \['actions'\]; valid keys are \['robot_st"):
        TransitionDataset.from_dict({**arrays(), "actions": np.zeros((40, 3))})
    with pytest.raises(ValueError, match=r"missing required keys \['next_robot_state'\]"):
        TransitionDataset.from_dict({k: arrays()[k] for k in ("robot_state", "action")})


def test_metadata_is_validated():
    with pytest.raises(ValueError, match=r"missing required keys \['seed'\]"):
        TransitionDataset.from_dict(arrays(), metadata={"task": "Door", "source": "x"})
    with pytest.raises(ValueError, match=r"JSON-serialisable"):
        TransitionDataset.from_dict(arrays(), metadata={**META, "bad": object()})


def test_missing_file_raises(tmp_path):
    with pytest.raises(FileNotFoundError, match="nothing.npz"):
        TransitionDataset.load(tmp_path / "nothing.npz")


def test_wrong_format_and_contents_raise(tmp_path):
    d = {k: v.astype(np.float32) for k, v in arrays().items() if k not in ("done", "episode")}
    meta = np.array(json.dumps(META))
    np.savez_compressed(tmp_path / "old.npz", __format__=np.array("laser-transitions/0"),
                        __metadata__=meta, **d)
    with pytest.raises(ValueError, match=r"'laser-transitions/0' is not 'laser-transitions/1'"):
        TransitionDataset.load(tmp_path / "old.npz")
    np.savez_compressed(tmp_path / "nofmt.npz", __metadata__=meta, **d)
    with pytest.raises(ValueError, match=r"format None"):
        TransitionDataset.load(tmp_path / "nofmt.npz")
    del d["action"]
    np.savez_compressed(tmp_path / "noact.npz", __format__=np.array(FORMAT), __metadata__=meta, **d)
    with pytest.raises(ValueError, match=r"missing required arrays \['action'\]"):
        TransitionDataset.load(tmp_path / "noact.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match=r"not a readable .npz"):
        TransitionDataset.load(tmp_path / "junk.npz")


def test_split_by_episode_has_no_leakage():
    ds = TransitionDataset.from_dict(arrays(n=200, episodes=20), metadata=META)
    train, val = ds.split(0.25, seed=1)
    assert len(train) + len(val) == len(ds)
    assert not set(train.episode) & set(val.episode)
    assert len(set(val.episode)) == 5  # round(0.25 * 20) episodes
    assert train.metadata["split"] == "train" and val.metadata["split"] == "val"
    again_train, _ = ds.split(0.25, seed=1)
    other_train, _ = ds.split(0.25, seed=2)
    assert again_train == train and not np.array_equal(other_train.episode, train.episode)


def test_split_by_rows_without_episode():
    d = {k: v for k, v in arrays(n=100, episodes=10).items() if k != "episode"}
    train, val = TransitionDataset.from_dict(d, metadata=META).split(0.1, seed=0)
    assert (len(train), len(val)) == (90, 10)
    rows = {tuple(r) for r in train.robot_state} & {tuple(r) for r in val.robot_state}
    assert not rows
    train0, val0 = TransitionDataset.from_dict(d, metadata=META).split(0.0, seed=0)
    assert (len(train0), len(val0)) == (100, 0)
    with pytest.raises(ValueError, match=r"val_fraction must be in \[0, 1\)"):
        TransitionDataset.from_dict(d, metadata=META).split(1.0, seed=0)
