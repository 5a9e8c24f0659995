"""What a run folder records about itself, and whether that makes the run done.

A run's *request* is what it was asked to do: the notebook, its typed config (every field,
defaults included, so a changed default changes it too; a field added after runs were recorded
only when set away from the value those runs had: ``NotebookConfig.ADDED_FIELDS``) and the
identity of everything it reads that another run or the repository made (``depends``: a run
folder -> that run's identity, a file -> ``sha256:<checksum>``). Its *identity* is the SHA-256 of
the request (canonical JSON). ``request.json`` is written when the run starts, ``status.json``
when it ends; a done status carries the identity and the checksum of each artefact that later
runs read (the config's ``artefacts()``).

A run is **finished** (``finished``: the one definition the sweep, the analysis, the report and
the figures notebook use) when its status is done for the request its request.json records and
every artefact its status recorded has its recorded checksum; an artefact git keeps out of the
results (``NOT_IN_GIT``) may be absent, as in a fresh clone. A done status whose record no longer
holds (an artefact changed, e.g. a curve cut short) is **damaged**: its curve is not used, and the
next sweep reruns it. A finished run is **done** for a sweep when its recorded identity is the one
asked for now and every artefact later runs read exists with its recorded checksum. A folder whose recorded request differs from
the one asked for is a **conflict**: the sweep refuses it, saying what differs (or, with
``--replace``, moves it aside and reruns). Folders written before identities existed (a
``params.json`` and no ``request.json``: the committed quick results of 2026-12-12) are **legacy**:
never done; rerun in place when their params equal the ones asked for, a conflict otherwise.
Code is not part of the identity: a code change alone does not rerun finished runs.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

REQUEST = "request.json"  # written when a run starts
STATUS = "status.json"  # written last, when it ends
# Artefacts git keeps out of results/ (.gitignore; tests/test_analysis.py checks this against it): a
# fresh clone of a finished run lacks them, and the next sweep makes them again where a later run
# reads them; their absence damages no record (every other recorded artefact must be there).
NOT_IN_GIT = ("expert.npz", "model_final.zip", "actor.pt")


def run_name(*values: Any, seed: int) -> str:
    """A run folder's name: its swept values, then its seed, e.g. ``run_name("door", "CDVAE", seed=0)``
    is ``door-CDVAE-s0`` (an expert run: ``door-s0``)."""
    return "-".join([*(str(v) for v in values), f"s{seed}"])


def parse_run_name(name: str) -> tuple[str, int | None]:
    """``run_name``'s inverse: (the swept values as one string, the seed), e.g. ("door-CDVAE", 0);
    (name, None) for a name that ends in no seed."""
    prefix, sep, seed = name.rpartition("-s")
    return (prefix, int(seed)) if sep and prefix and seed.isdigit() else (name, None)


def sha256(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def identity(request: dict[str, Any]) -> str:
    """SHA-256 of a request's canonical JSON (sorted keys)."""
    return hashlib.sha256(json.dumps(request, sort_keys=True, default=str).encode()).hexdigest()


def read_json(path: Path) -> dict[str, Any] | None:
    """A JSON file's content, or None when it is missing or unreadable (a half-written file)."""
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None


def artefact_problem(run_dir: Path, recorded: dict[str, str], needed: list[str]) -> str | None:
    """Why the artefacts later runs read of a run ``finished`` accepted are not usable (no recorded
    checksum, or missing: a git-ignored one in a fresh clone), or None. ``finished`` has already
    checked the bytes of every recorded artefact that is there, so none is hashed again."""
    for name in needed:
        if name not in recorded:
            return f"{name} has no recorded checksum"
        if not (run_dir / name).is_file():
            return f"{name} is missing"
    return None


def damage(run_dir: Path, recorded: dict[str, str]) -> str | None:
    """Why the artefacts a done status recorded (name -> sha256) no longer hold: one with other
    bytes, or missing when git keeps it (not in ``NOT_IN_GIT``); None when they hold."""
    for name, digest in recorded.items():
        path = run_dir / name
        if not path.is_file():
            if name in NOT_IN_GIT:
                continue
            return f"{name} is missing"
        if sha256(path) != digest:
            return f"{name} does not match its recorded checksum"
    return None


def finished(run_dir: Path) -> tuple[bool, str]:
    """(True, "") when ``run_dir`` holds a finished run, else (False, why): its status.json says done,
    for the request its request.json records, and every artefact it recorded holds (``damage``).
    A folder the sweep did not make (a curve.csv alone, or a legacy record without request.json) is
    finished unless a status.json says otherwise."""
    request, status = read_json(run_dir / REQUEST), read_json(run_dir / STATUS)
    if request is None and (run_dir / REQUEST).exists():
        return False, "request.json is unreadable"
    if status is None:
        if request is None and not (run_dir / STATUS).exists():
            return True, ""
        return False, "status.json is unreadable" if (run_dir / STATUS).exists() else "not finished"
    if status.get("status") != "done":
        return False, f"not done ({status.get('status')})"
    if request is not None and status.get("identity") != request.get("identity"):
        return False, "status.json is of another request"
    problem = damage(run_dir, status.get("artefacts", {})) if request is not None else None
    return problem is None, problem or ""


def finished_run(run_dir: Path) -> bool:
    """Whether a run folder's curve is a finished run's (``finished``, as the sweep judges
    it): its status says done and every artefact it recorded has its recorded checksum; a folder the
    sweep did not make (a curve.csv alone) counts. A damaged record (e.g. a curve cut short after the
    run finished) does not: the report lists it (``report.runs_not_done``)."""
    return finished(run_dir)[0]


def damaged(run_dir: Path) -> str | None:
    """Why a run folder whose status says done is not finished (``finished``), or None: the record
    of a run that did finish no longer holds."""
    status = read_json(run_dir / STATUS) or {}
    if status.get("status") != "done":
        return None
    ok, why = finished(run_dir)
    return None if ok else why


def checksums(run_dir: Path, names: list[str]) -> tuple[dict[str, str], list[str]]:
    """({name: sha256} of the artefacts present, [names missing])."""
    present = {n: sha256(run_dir / n) for n in names if (run_dir / n).is_file()}
    return present, [n for n in names if n not in present]


def diff(recorded: dict[str, Any], asked: dict[str, Any]) -> list[str]:
    """Lines ``key: recorded -> asked`` for every key whose value differs."""
    out = []
    for key in sorted(set(recorded) | set(asked)):
        old, new = recorded.get(key, "<unset>"), asked.get(key, "<unset>")
        if old != new:
            out.append(f"{key}: {old!r} -> {new!r}")
    return out


def record_state(run_dir: Path, params: dict[str, Any], config: dict[str, Any], ident: str | None,
                 artefacts: list[str], depends: dict[str, str] | None = None,
                 asked: dict[str, Any] | None = None) -> tuple[str, str]:
    """(state, why) of a run folder for the run asked with ``params`` (``config``: its config with
    every field, defaults included; once its dependencies are known, ``ident``, ``depends`` and the
    whole request ``asked``, whose other entries, e.g. a task's revision, are named when they differ).
    state: "done", "todo" or "conflict"."""
    request = read_json(run_dir / REQUEST)
    if request is None:
        old = read_json(run_dir / "params.json")
        if old is None:
            return "todo", "not started"
        changes = diff(old, params)
        if changes:
            return "conflict", "legacy record (no identity) asked other parameters: " + "; ".join(changes)
        return "todo", "legacy record without an identity: run again"
    changes = diff(request.get("config", {}), config)
    if changes:
        return "conflict", "parameters changed: " + "; ".join(changes)
    if ident is not None and request.get("identity") != ident:
        others = ("identity", "config", "depends")
        changes = diff({k: v for k, v in request.items() if k not in others},
                       {k: v for k, v in (asked or {}).items() if k not in others})
        if changes:
            return "conflict", "request changed: " + "; ".join(changes)
        changes = diff(request.get("depends", {}), depends or {})
        return "conflict", "dependencies changed: " + ("; ".join(changes) or "notebook")
    status = read_json(run_dir / STATUS)
    if status is None:
        return "todo", "started, not finished (resumes from its checkpoint)"
    if status.get("status") != "done":
        return "todo", f"{status.get('status')} before: {status.get('error', '')[:200]}"
    if ident is not None and status.get("identity") != ident:
        return "todo", "status.json is of another request"
    ok, problem = finished(run_dir)
    if ok:
        problem = artefact_problem(run_dir, status.get("artefacts", {}), artefacts)
    if problem:
        return "todo", f"rebuilding: {problem}"
    return "done", ""


def done_identity(run_dir: Path, artefacts: list[str] | None = None) -> tuple[str | None, str]:
    """(identity, "") of a done run folder whose recorded artefacts all match, else (None, why).
    ``artefacts``: names to check; None checks every artefact the status recorded."""
    request, status = read_json(run_dir / REQUEST), read_json(run_dir / STATUS)
    if request is None:
        return None, "no request.json (not run with run identities)" if run_dir.is_dir() else "does not exist"
    if status is None or status.get("status") != "done":
        return None, f"not done ({(status or {}).get('status', 'not finished')})"
    ok, problem = finished(run_dir)
    if ok:
        recorded = status.get("artefacts", {})
        problem = artefact_problem(run_dir, recorded, list(recorded) if artefacts is None else artefacts)
    if problem:
        return None, problem
    return status["identity"], ""
