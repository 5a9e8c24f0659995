"""The (s, a, s') transition dataset that LASER is trained on (paper Sec. IV-B).

LASER learns from "triplets of state, action, next state" collected by an expert (offline
LASER) or from a replay buffer (online LASER). Only the robot part of the state, s_r, enters
the LASER losses (Eqs. 1-3); the rest of the observation is kept optionally for analysis.

Arrays (N = number of transitions; units are those of the environment that produced them):

    robot_state       (N, d_r) float32  robot state s_r (proprioception: joint sin/cos, joint
                                        velocities, gripper, end-effector pose)
    action            (N, d_a) float32  action a in the original action space (e.g. joint
                                        torques for Door, joint-position deltas for Wipe)
    next_robot_state  (N, d_r) float32  robot state s_r' after applying a
    obs, next_obs     (N, d_o) float32  optional full observation before / after
    reward            (N,)     float32  optional reward of the transition
    done              (N,)     bool     optional: episode ended (terminated) at this transition
    episode           (N,)     int64    optional episode index (used to split without leakage)

File format ("laser-transitions/1"): ONE ``.npz`` written by ``np.savez_compressed`` holding
    - one array per field above that is present, under the field's name;
    - ``__format__``: 0-d unicode array, the string "laser-transitions/1";
    - ``__metadata__``: 0-d unicode array, the metadata dict as a JSON string. Required keys:
      ``task`` (str or null), ``source`` (e.g. "expert:<checkpoint path>" or "synthetic"),
      ``seed`` (int or null); any other JSON-serialisable keys are kept.
No pickled objects are stored: ``np.load(path, allow_pickle=False)`` reads it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

FORMAT = "laser-transitions/1"
REQUIRED_ARRAYS = ("robot_state", "action", "next_robot_state")
OPTIONAL_ARRAYS = ("obs", "next_obs", "reward", "done", "episode")
ARRAY_FIELDS = REQUIRED_ARRAYS + OPTIONAL_ARRAYS
REQUIRED_METADATA = ("task", "source", "seed")
# Rank and dtype per field; 2-D fields are (N, d), 1-D fields are (N,).
_RANK = {"robot_state": 2, "action": 2, "next_robot_state": 2, "obs": 2, "next_obs": 2,
         "reward": 1, "done": 1, "episode": 1}
_DTYPE = {"done": np.bool_, "episode": np.int64}  # everything else float32


def _check_finite(name: str, x: np.ndarray) -> None:
    """Raise ValueError naming the field, the count of NaN/inf entries and the first bad row."""
    bad = ~np.isfinite(x)
    if bad.any():
        rows = np.nonzero(bad.reshape(len(x), -1).any(axis=1))[0] if x.ndim else [0]
        raise ValueError(f"{name}: {int(bad.sum())} non-finite (NaN/inf) entries, "
                         f"first in row {int(rows[0])}")


def _convert(name: str, value: Any) -> np.ndarray:
    """Cast one field to its dtype, checking finiteness and (for done/episode) integrality."""
    raw = np.asarray(value)
    if raw.dtype.kind not in "biuf":
        raise ValueError(f"{name}: expected a numeric array, got dtype {raw.dtype}")
    target = _DTYPE.get(name, np.float32)
    if target is np.float32:
        out = raw.astype(np.float32, copy=False)  # no copy when already float32
        _check_finite(name, out)  # also catches float64 values beyond float32 range (-> inf)
        return out
    if raw.dtype.kind == "f":
        _check_finite(name, raw)
    if name == "done" and not np.isin(raw, (0, 1)).all():
        raise ValueError("done: values must be 0/1 or bool")
    if name == "episode" and raw.dtype.kind == "f" and not np.array_equal(raw, np.round(raw)):
        raise ValueError("episode: values must be integers")
    return raw.astype(target, copy=False)


def _check_array_keys(keys: Mapping[str, Any], where: str, noun: str) -> None:
    """Raise ValueError naming unknown array ``noun`` (and the valid ones) or missing required ones."""
    unknown = sorted(set(keys) - set(ARRAY_FIELDS))
    if unknown:
        raise ValueError(f"{where}unknown {noun} {unknown}; valid {noun} are {list(ARRAY_FIELDS)}")
    missing = [k for k in REQUIRED_ARRAYS if k not in keys]
    if missing:
        raise ValueError(f"{where}missing required {noun} {missing}")


@dataclass(eq=False)
class TransitionDataset:
    """N transitions (s_r, a, s_r') plus optional observation/reward/done/episode arrays.

    Arrays are converted to their dtypes (see module docstring) and validated on construction;
    call ``validate()`` again after mutating arrays in place.
    """

    robot_state: np.ndarray  # (N, d_r) float32, s_r
    action: np.ndarray  # (N, d_a) float32, a in the original action space
    next_robot_state: np.ndarray  # (N, d_r) float32, s_r'
    metadata: dict = field(default_factory=lambda: {"task": None, "source": "unspecified",
                                                    "seed": None})
    obs: np.ndarray | None = None  # (N, d_o) float32
    next_obs: np.ndarray | None = None  # (N, d_o) float32
    reward: np.ndarray | None = None  # (N,) float32
    done: np.ndarray | None = None  # (N,) bool
    episode: np.ndarray | None = None  # (N,) int64

    def __post_init__(self) -> None:
        self.validate()

    # ---------------------------------------------------------------- validation
    def validate(self) -> None:
        """Convert dtypes and check shapes, finiteness and metadata; raise ValueError if wrong."""
        for name in ARRAY_FIELDS:
            value = getattr(self, name)
            if value is None:
                if name in REQUIRED_ARRAYS:
                    raise ValueError(f"{name} is required")
                continue
            arr = _convert(name, value)
            if arr.ndim != _RANK[name]:
                want = "(N, d)" if _RANK[name] == 2 else "(N,)"
                raise ValueError(f"{name}: expected shape {want}, got {arr.shape}")
            setattr(self, name, arr)
        n = len(self.robot_state)
        for name in ARRAY_FIELDS:
            value = getattr(self, name)
            if value is not None and len(value) != n:
                raise ValueError(f"{name}: has {len(value)} rows, robot_state has {n} "
                                 "(all arrays must have the same N)")
        if self.next_robot_state.shape[1] != self.robot_state.shape[1]:
            raise ValueError(f"next_robot_state: dim {self.next_robot_state.shape[1]} != "
                             f"robot_state dim {self.robot_state.shape[1]}")
        if self.obs is not None and self.next_obs is not None and \
                self.obs.shape[1] != self.next_obs.shape[1]:
            raise ValueError(f"next_obs: dim {self.next_obs.shape[1]} != "
                             f"obs dim {self.obs.shape[1]}")
        self._validate_metadata()

    def _validate_metadata(self) -> None:
        if not isinstance(self.metadata, dict):
            raise ValueError(f"metadata must be a dict, got {type(self.metadata).__name__}")
        missing = [k for k in REQUIRED_METADATA if k not in self.metadata]
        if missing:
            raise ValueError(f"metadata is missing required keys {missing} "
                             f"(required: {list(REQUIRED_METADATA)})")
        if self.metadata["task"] is not None and not isinstance(self.metadata["task"], str):
            raise ValueError("metadata['task'] must be a str or None, "
                             f"got {self.metadata['task']!r}")
        try:
            json.dumps(self.metadata)
        except TypeError as err:
            raise ValueError(f"metadata must be JSON-serialisable: {err}") from None

    # ---------------------------------------------------------------- basics
    def __len__(self) -> int:
        return len(self.robot_state)

    @property
    def robot_state_dim(self) -> int:
        """d_r, the width of robot_state / next_robot_state."""
        return int(self.robot_state.shape[1])

    @property
    def action_dim(self) -> int:
        """d_a, the width of action."""
        return int(self.action.shape[1])

    def arrays(self) -> dict[str, np.ndarray]:
        """The present array fields by name (no copies)."""
        return {n: getattr(self, n) for n in ARRAY_FIELDS if getattr(self, n) is not None}

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, TransitionDataset):
            return NotImplemented
        mine, theirs = self.arrays(), other.arrays()
        return (mine.keys() == theirs.keys() and self.metadata == other.metadata
                and all(np.array_equal(mine[k], theirs[k]) for k in mine))

    __hash__ = None  # mutable container

    # ---------------------------------------------------------------- construction
    @classmethod
    def from_dict(cls, d: Mapping[str, Any], metadata: dict | None = None) -> "TransitionDataset":
        """Build from a dict of arrays (keys: the field names); unknown keys raise ValueError.

        Without ``metadata`` the dataset gets {"task": None, "source": "dict", "seed": None}.
        """
        _check_array_keys(d, "", "keys")
        meta = dict(metadata) if metadata is not None else \
            {"task": None, "source": "dict", "seed": None}
        return cls(metadata=meta, **dict(d))

    def subset(self, rows: np.ndarray) -> "TransitionDataset":
        """A new dataset holding the given rows (an index or boolean array), metadata copied."""
        return TransitionDataset(metadata=dict(self.metadata),
                                 **{k: v[rows] for k, v in self.arrays().items()})

    def split(self, val_fraction: float,
              seed: int) -> tuple["TransitionDataset", "TransitionDataset"]:
        """(train, val) with a seeded permutation; whole episodes go to one side when present.

        The number of validation units (episodes, or rows without ``episode``) is
        round(val_fraction * units), at least 1 when val_fraction > 0, and always leaves one
        unit for training. Metadata gets ``"split": "train" | "val"``.
        """
        if not 0.0 <= val_fraction < 1.0:
            raise ValueError(f"val_fraction must be in [0, 1), got {val_fraction}")
        units = np.unique(self.episode) if self.episode is not None else np.arange(len(self))
        if len(units) < 2 and val_fraction > 0:
            raise ValueError(f"cannot split {len(units)} episode(s)/row(s) into train and val")
        n_val = 0 if val_fraction == 0 else min(max(1, round(val_fraction * len(units))),
                                                  len(units) - 1)
        val_units = np.random.default_rng(seed).permutation(units)[:n_val]
        keys = self.episode if self.episode is not None else np.arange(len(self))
        is_val = np.isin(keys, val_units)
        train, val = self.subset(~is_val), self.subset(is_val)
        train.metadata["split"], val.metadata["split"] = "train", "val"
        return train, val

    # ---------------------------------------------------------------- files
    def save(self, path: str | Path) -> Path:
        """Write ONE compressed ``.npz`` (format in the module docstring); return its path.

        numpy appends ``.npz`` when the name lacks it; the returned path is the file written.
        """
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_name(path.name + ".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, __format__=np.array(FORMAT),
                            __metadata__=np.array(json.dumps(self.metadata)), **self.arrays())
        return path

    @classmethod
    def load(cls, path: str | Path) -> "TransitionDataset":
        """Read a file written by ``save``; FileNotFoundError / ValueError saying what is wrong."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"transition dataset file not found: {path}")
        try:
            with np.load(path, allow_pickle=False) as npz:
                content = {k: npz[k] for k in npz.files}
        except (OSError, ValueError) as err:
            raise ValueError(f"{path}: not a readable .npz transition file ({err})") from None
        fmt = str(content.pop("__format__")) if "__format__" in content else None
        if fmt != FORMAT:
            raise ValueError(f"{path}: format {fmt!r} is not {FORMAT!r}")
        if "__metadata__" not in content:
            raise ValueError(f"{path}: missing __metadata__")
        try:
            metadata = json.loads(str(content.pop("__metadata__")))
        except json.JSONDecodeError as err:
            raise ValueError(f"{path}: __metadata__ is not valid JSON ({err})") from None
        _check_array_keys(content, f"{path}: ", "arrays")
        try:
            return cls(metadata=metadata, **content)
        except ValueError as err:
            raise ValueError(f"{path}: {err}") from None

