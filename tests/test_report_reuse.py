"""A report's solve reused by the next report into the same folder only when nothing that made it changed: the
input files (SHA-256), the software, the options that reach the solve, result.json and the pickle as written,
the folder one ``boresight report`` wrote; end to end: the page re-rendered from the reused solve."""

from __future__ import annotations

import hashlib
import json
import shutil
from types import SimpleNamespace

import pytest

from boresight.errors import InputError
from boresight.formats.paths import write_marker
from boresight.reports import reuse

OPTIONS = reuse.solve_options(mc_trials=100, posterior_steps=200, solve_posterior=False, requirements={})


@pytest.fixture(autouse=True)
def own_secret(tmp_path, monkeypatch):
    """This test's user: its own cache folder, so the keys' secret is made here, not in the real home."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))


@pytest.fixture
def folders(tmp_path):
    """A session of two files and a report folder holding the solve of it (a stand-in with its files' hashes)."""
    session, out = tmp_path / "session", tmp_path / "out"
    (session / "gnss").mkdir(parents=True)
    (session / "session.toml").write_text("[session]\n")
    (session / "gnss" / "target.pos").write_text("% rows\n")
    files = {f: hashlib.sha256((session / f).read_bytes()).hexdigest() for f in ("session.toml", "gnss/target.pos")}
    out.mkdir()
    (out / "result.json").write_text('{"cameras": []}\n')
    reuse.save_solve(out, SimpleNamespace(session=SimpleNamespace(files=files), note="solved"), session, OPTIONS)
    write_marker(out, command="report")
    return session, out


def test_reused_only_when_inputs_software_options_and_outputs_are_unchanged(folders, monkeypatch):
    session, out = folders
    assert reuse.reusable(out, session, OPTIONS)
    assert reuse.load_solve(out).note == "solved"
    # the options that reach the solve; the posterior's steps only when the solve samples it
    assert not reuse.reusable(out, session, {**OPTIONS, "mc_trials": 101})
    assert not reuse.reusable(out, session, {**OPTIONS, "requirements": {"min_points": 4}})
    assert reuse.solve_options(mc_trials=100, posterior_steps=999, solve_posterior=False, requirements={}) == OPTIONS
    assert reuse.solve_options(mc_trials=100, posterior_steps=999, solve_posterior=True, requirements={}) != OPTIONS
    monkeypatch.setattr(reuse, "__version__", "9.9.9")                       # another boresight
    assert not reuse.reusable(out, session, OPTIONS)


@pytest.mark.parametrize("change", ["input byte", "input removed", "result.json", "pickle", "key", "marker",
                                    "other session"])
def test_any_change_solves_again(folders, change, tmp_path):
    session, out = folders
    if change == "input byte":
        (session / "gnss" / "target.pos").write_text("% rowS\n")
    elif change == "input removed":
        (session / "gnss" / "target.pos").unlink()
    elif change == "result.json":
        (out / "result.json").write_text('{"cameras": [] }\n')               # edited by hand: not its own
    elif change == "pickle":
        (out / reuse.SOLVE_FILE).write_bytes((out / reuse.SOLVE_FILE).read_bytes() + b"\0")
    elif change == "key":
        (out / reuse.KEY_FILE).write_text("{not json")
    elif change == "marker":
        write_marker(out, command="solve")
    else:
        shutil.copytree(session, tmp_path / "copy")
        session = tmp_path / "copy"
    assert not reuse.reusable(out, session, OPTIONS)


def test_a_pickle_changed_after_the_check_is_not_loaded(folders):
    session, out = folders
    assert reuse.reusable(out, session, OPTIONS)
    (out / reuse.SOLVE_FILE).write_bytes(b"not the pickle that was checked")
    with pytest.raises(InputError, match="changed while the report started"):
        reuse.load_solve(out)


@pytest.mark.slow
def test_report_again_reuses_its_solve_and_renders_the_same_numbers(tmp_path):
    from boresight.reports.session_report import run_report
    from boresight.simulate import simulate_session

    session, out = tmp_path / "sim", tmp_path / "out"
    simulate_session(session, preset="paper", seed=3, grid=(3, 2), camera_ids=("ir",))   # one small camera: cheap
    said = []
    first = run_report(session, out, mc_trials=50, posterior_steps=0, say=said.append)
    assert said == []                                                          # nothing to reuse yet
    write_marker(out, command="report")                                      # as the command line does
    before = (out / "result.json").read_bytes()
    again = run_report(session, out, mc_trials=50, posterior_steps=0, say=said.append)
    assert len(said) == 1 and said[0].startswith(f"reusing {out / 'result.json'}")
    assert again == first and (out / "result.json").read_bytes() == before
    assert json.loads((out / reuse.KEY_FILE).read_text())["options"]["mc_trials"] == 50
    assert 'id="summary"' in (out / "report.html").read_text()
    write_marker(out, command="report")
    run_report(session, out, mc_trials=50, posterior_steps=0, say=said.append, reuse=False)
    assert len(said) == 1                                                     # --no-reuse: solved again


def test_a_report_folder_made_elsewhere_is_never_unpickled(folders, tmp_path, monkeypatch):
    """A key whose hashes all match but whose MAC another user's secret made (a folder copied from elsewhere,
    or forged next to a pickle of one's own) is not reused, and load_solve refuses it."""
    session, out = folders
    assert reuse.reusable(out, session, OPTIONS)
    secret = (tmp_path / "cache" / "boresight" / reuse.SECRET_FILE).read_bytes()
    assert len(secret) == 32 and (tmp_path / "cache" / "boresight" / reuse.SECRET_FILE).stat().st_mode & 0o077 == 0
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "another-user"))
    assert not reuse.reusable(out, session, OPTIONS)
    with pytest.raises(InputError):
        reuse.load_solve(out)
    key = json.loads((out / reuse.KEY_FILE).read_text())
    key["mac"] = "0" * 64                                       # hashes right, MAC guessed
    (out / reuse.KEY_FILE).write_text(json.dumps(key))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    assert not reuse.reusable(out, session, OPTIONS)
