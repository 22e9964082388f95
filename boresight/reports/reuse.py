"""A report's solve kept for the next report into the same folder: ``boresight report`` re-rendered (a new
figure, a fixed typo in the template) reuses the result.json it wrote itself instead of solving again, when
nothing that made it changed: every input file the session's loader read (the same SHA-256 as recorded when it
was solved), the session folder, the software (boresight, Python, numpy, pandas) and the options that reach the
solve (``mc_trials``, ``requirements``, ``solve_posterior`` and, with it, ``posterior_steps``).

The notebook writes, next to ``result.json``, the solved ``SessionResult`` (``SOLVE_FILE``, a pickle: the figures
draw from it, and result.json alone does not hold the points' pixels, the windows' samples or the Monte Carlo's
draws) and its key (``KEY_FILE``, JSON: the inputs' hashes, the software, the options and the SHA-256 of both
``result.json`` and the pickle). :func:`reusable` checks the key against the session on disk, before any
notebook starts; the pickle is read only when the folder is one ``boresight report`` wrote (its marker) and
result.json and the pickle are, byte for byte, the ones the key was written with, and the key carries the MAC
(HMAC-SHA256) that only this user's secret gives (``SECRET_FILE`` under ``$XDG_CACHE_HOME/boresight``, made
on first use, readable by the user alone): a changed file, or a report folder made elsewhere (a key whose
hashes were written to match), is never unpickled (it is solved again). Without a usable secret nothing is
reused. ``--no-reuse`` always solves.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import os
import pickle
import platform
from pathlib import Path

from .. import __version__

__all__ = ["SOLVE_FILE", "KEY_FILE", "SECRET_FILE", "solve_options", "reusable", "save_solve", "load_solve",
           "copy_reused"]

SOLVE_FILE = ".solve.pickle"
KEY_FILE = ".solve-key.json"
SECRET_FILE = "reuse-secret"


def _secret() -> bytes | None:
    """This user's secret of the keys' MAC (32 random bytes, made on first use, mode 0600); None when it can be
    neither read nor made (then nothing is reused)."""
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "boresight"
    path = base / SECRET_FILE
    try:
        data = path.read_bytes()
        if len(data) >= 32:
            return data
    except OSError:
        pass
    try:
        base.mkdir(parents=True, exist_ok=True, mode=0o700)
        tmp = base / f".{SECRET_FILE}.{os.getpid()}"
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "wb") as f:
            f.write(os.urandom(32))
        os.replace(tmp, path)
        return path.read_bytes()
    except OSError:
        return None


def _mac(key: dict) -> str | None:
    """The key's HMAC-SHA256 under this user's secret (its ``mac`` field left out), or None without a secret."""
    secret = _secret()
    if secret is None:
        return None
    text = json.dumps({k: v for k, v in key.items() if k != "mac"}, sort_keys=True)
    return hmac.new(secret, text.encode("utf-8"), "sha256").hexdigest()


def _sha256(path: Path) -> str | None:
    h = hashlib.sha256()
    try:
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
    except OSError:
        return None
    return h.hexdigest()


def _software() -> dict:
    """The versions the pickle depends on, read from the installed distributions (numpy and pandas not imported:
    the process that checks the key only starts the notebook)."""
    from importlib.metadata import version
    return {"boresight": __version__, "python": platform.python_version(), "numpy": version("numpy"),
            "pandas": version("pandas")}


def solve_options(*, mc_trials: int, posterior_steps: int, solve_posterior: bool, requirements: dict) -> dict:
    """The report's options that reach the solve (the others, e.g. the lever arm, change figures only)."""
    return {"mc_trials": int(mc_trials), "solve_posterior": bool(solve_posterior),
            "posterior_steps": int(posterior_steps) if solve_posterior else 0,
            "requirements": json.loads(json.dumps(requirements or {}))}


def _key(session_dir: Path, files: dict, options: dict) -> dict:
    return {"session": str(Path(session_dir).resolve()), "files": dict(sorted(files.items())),
            "software": _software(), "options": options}


def save_solve(out_dir, sol, session_dir, options: dict) -> None:
    """Write ``SOLVE_FILE`` and ``KEY_FILE`` into ``out_dir`` (the report's staging folder), after its
    ``result.json``."""
    out_dir = Path(out_dir)
    (out_dir / SOLVE_FILE).write_bytes(pickle.dumps(sol, protocol=pickle.HIGHEST_PROTOCOL))
    key = _key(session_dir, sol.session.files, options)
    key["sha256"] = {name: _sha256(out_dir / name) for name in ("result.json", SOLVE_FILE)}
    key["mac"] = _mac(key)
    (out_dir / KEY_FILE).write_text(json.dumps(key, indent=1) + "\n", encoding="utf-8")


def reusable(out_dir, session_dir, options: dict) -> bool:
    """Whether ``out_dir`` holds a solve :func:`load_solve` may reuse for ``session_dir`` with ``options``: the
    folder written by ``boresight report``, its key's inputs, software and options those of now, result.json and
    the pickle the ones the key was written with."""
    from ..formats.paths import read_marker

    out_dir, session_dir = Path(out_dir), Path(session_dir).resolve()
    try:
        key = json.loads((out_dir / KEY_FILE).read_text(encoding="utf-8"))
        marker = read_marker(out_dir)
    except (OSError, ValueError):
        return False
    if not isinstance(key, dict) or not isinstance(key.get("files"), dict) or not isinstance(key.get("sha256"), dict):
        return False
    mac = _mac(key)
    if mac is None or not isinstance(key.get("mac"), str) or not hmac.compare_digest(key["mac"], mac):
        return False                                  # not written by this user's boresight: never unpickled
    if (marker or {}).get("command") != "report" or not {"result.json", SOLVE_FILE, KEY_FILE} <= set(
            (marker or {}).get("entries") or []):
        return False
    now = _key(session_dir, {f: _sha256(session_dir / f) for f in key["files"]}, options)
    if any(key.get(k) != now[k] for k in now):
        return False
    return all(_sha256(out_dir / name) == h for name, h in key["sha256"].items()) and len(key["sha256"]) == 2


def load_solve(out_dir):
    """The ``SessionResult`` of ``out_dir`` (checked by :func:`reusable` first). The pickle's bytes are read once
    and unpickled only when their SHA-256 is still the key's (InputError otherwise: the folder changed since)."""
    from ..errors import InputError

    out_dir = Path(out_dir)
    data = (out_dir / SOLVE_FILE).read_bytes()
    key = json.loads((out_dir / KEY_FILE).read_text(encoding="utf-8"))
    mac = _mac(key)
    if mac is None or key.get("mac") != mac or hashlib.sha256(data).hexdigest() != key["sha256"][SOLVE_FILE]:
        raise InputError("changed while the report started: report again", file=out_dir / SOLVE_FILE)
    return pickle.loads(data)  # noqa: S301 - only a pickle this user's boresight wrote: its key's MAC and SHA-256


def copy_reused(src_dir, dst_dir) -> None:
    """The reused files (result.json, the pickle and its key) linked or copied into the staging folder, so the
    report's outputs are whole again."""
    import shutil
    for name in ("result.json", SOLVE_FILE, KEY_FILE):
        try:
            os.link(Path(src_dir) / name, Path(dst_dir) / name)
        except OSError:
            shutil.copy2(Path(src_dir) / name, Path(dst_dir) / name)
