"""A fresh clone: what git lacks (git-ignored artefacts) is rebuilt, and nothing is skipped that
the clone has not got. Runs the real sweep and notebooks on a tiny profile (door only, smoke)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
GIT_ENV = {"GIT_AUTHOR_NAME": "test", "GIT_AUTHOR_EMAIL": "test@example.com", "GIT_COMMITTER_NAME": "test",
           "GIT_COMMITTER_EMAIL": "test@example.com"}


def git(cwd: Path, *args: str) -> str:
    return subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True, text=True,
                          env=dict(os.environ, **GIT_ENV)).stdout.strip()


def clone(source: Path, dest: Path) -> Path:
    """``git clone`` of ``source``'s checked-out commit (what a new user gets)."""
    head = git(source, "rev-parse", "HEAD")
    git(source.parent, "clone", "--quiet", str(source), str(dest))
    git(dest, "checkout", "--quiet", "--detach", head)
    return dest


def tiny_params(folder: Path) -> list[Path]:
    """The experts and offline smoke profiles on Door only (offline: one LASER run)."""
    folder.mkdir()
    out = []
    for experiment, extra in [("experts", {}), ("offline", {"variant": ["CDVAE"]})]:
        spec = yaml.safe_load((REPO / f"params/{experiment}.yaml").read_text())
        spec["defaults"]["task"] = ["door"]
        spec["profiles"]["smoke"].update(extra)
        out.append(folder / f"{experiment}.yaml")
        out[-1].write_text(yaml.safe_dump(spec))
    return out


def sweep(repo: Path, *args: str) -> subprocess.CompletedProcess:
    """``python -m laser_lib.sweep`` inside ``repo``, importing that repository's laser_lib."""
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=str(repo))
    return subprocess.run([sys.executable, "-m", "laser_lib.sweep", *args], cwd=repo, env=env,
                          capture_output=True, text=True)


def test_a_fresh_clone_rebuilds_what_git_lacks_and_skips_only_what_it_has(tmp_path):
    experts, offline = tiny_params(tmp_path / "params")
    # Someone runs the expert sweep and commits its results (git keeps the records, not expert.npz).
    first = clone(REPO, tmp_path / "first")
    done = sweep(first, str(experts), "--profile", "smoke", "--results", "results/tiny")
    assert done.returncode == 0, done.stderr[-3000:]
    git(first, "add", "-A", "results/tiny")
    git(first, "commit", "--quiet", "-m", "tiny expert run")
    committed = git(first, "ls-files", "results/tiny").split()
    run = "results/tiny/experts/door-s0"
    assert f"{run}/status.json" in committed and f"{run}/expert.npz" not in committed
    assert not any("checkpoints" in f or "model_final" in f for f in committed)
    recorded = json.loads((first / "results/tiny/experts/door-s0/status.json").read_text())

    # A new user clones it: the record says done, the data is not there.
    second = clone(first, tmp_path / "second")
    run_dir = second / "results/tiny/experts/door-s0"
    assert (run_dir / "status.json").is_file() and not (run_dir / "expert.npz").exists()
    status = sweep(second, "status", "results/tiny")
    assert "incomplete" in status.stdout and "model_final.zip is missing" in status.stdout
    rebuilt = sweep(second, str(experts), str(offline), "--profile", "smoke", "--results", "results/tiny")
    assert rebuilt.returncode == 0, rebuilt.stderr[-3000:]
    assert "[experts] door-s0: rebuilding: model_final.zip is missing" in rebuilt.stderr
    assert "[offline] door-CDVAE-s0: not started" in rebuilt.stderr
    assert "skipped" not in rebuilt.stderr  # nothing skipped that this clone had not got
    assert "2 runs done, 0 failed" in rebuilt.stdout
    again = json.loads((run_dir / "status.json").read_text())
    assert again["identity"] == recorded["identity"] and again["finished"] != recorded["finished"]
    assert (run_dir / "expert.npz").is_file()  # rebuilt, and the LASER run read it
    assert (second / "results/tiny/offline/door-CDVAE-s0/laser.pt").is_file()

    # Now everything is there: a rerun executes nothing.
    rerun = sweep(second, str(experts), str(offline), "--profile", "smoke", "--results", "results/tiny")
    assert rerun.returncode == 0, rerun.stderr[-3000:]
    assert rerun.stderr.count("skipped") == 2 and "not started" not in rerun.stderr
    assert json.loads((run_dir / "status.json").read_text())["finished"] == again["finished"]

    # The LASER run is committed too (curve, records, laser.pt; its final policy stays git-ignored):
    # a third clone finds it done, not a run to train again for want of model_final.zip.
    git(second, "add", "-A", "results/tiny")
    git(second, "commit", "--quiet", "-m", "tiny LASER run")
    assert "results/tiny/offline/door-CDVAE-s0/model_final.zip" not in git(second, "ls-files", "results/tiny").split()
    third = clone(second, tmp_path / "third")
    rows = {line.split()[1]: line.split()[2] for line in sweep(third, "status", "results/tiny").stdout.splitlines()[1:]}
    assert rows["door-CDVAE-s0"] == "done" and rows["door-s0"] == "incomplete"  # the expert lacks its episodes
