"""Paths from session files stay inside the session folder (lexically, before any file-system access);
outputs never are, or sit inside, the inputs."""

from __future__ import annotations

import builtins
import os
from pathlib import Path

import pytest

from boresight.errors import InputError
from boresight.formats.paths import check_output_path, resolve_inside

WHERE = {"file": "sess/acquisitions.csv", "line": 7, "field": "pan"}


@pytest.fixture
def sess(tmp_path) -> Path:
    root = tmp_path / "sess"
    (root / "images" / "pan").mkdir(parents=True)
    (root / "images" / "pan" / "T01.png").write_bytes(b"png")
    (root / "session.toml").write_text("name = 'x'\n")
    (tmp_path / "outside").mkdir()
    (tmp_path / "outside" / "T05.png").write_bytes(b"secret")
    return root


@pytest.mark.parametrize("value,expected", [
    ("images/pan/T01.png", "images/pan/T01.png"),
    ("a/../images/pan/T01.png", "images/pan/T01.png"),    # '..' that stays inside is fine
    ("./images/./pan/T01.png", "images/pan/T01.png"),
    ("images//pan/T01.png", "images/pan/T01.png"),
    ("images/pan/../../images/pan/T01.png", "images/pan/T01.png"),
    ("..T01.png", "..T01.png"),                           # a name starting with dots is not '..'
])
def test_paths_inside_are_accepted_and_normalised(sess, value, expected):
    p = resolve_inside(sess, value, **WHERE)
    assert p == sess / expected
    assert str(p).startswith(str(sess))


@pytest.mark.parametrize("value,words", [
    ("../outside/T05.png", "outside the session folder"),
    ("../../../../etc/passwd", "outside the session folder"),
    ("images/../../outside/T05.png", "outside the session folder"),
    ("images/pan/../../../sess2/x.png", "outside the session folder"),
    ("..", "outside the session folder"),
    ("/etc/passwd", "absolute path"),
    ("//server/share/x.png", "absolute path"),
    ("C:/Windows/win.ini", "absolute path"),
    ("c:x.png", "absolute path"),
    ("images\\pan\\T01.png", "backslash"),
    ("..\\..\\etc\\passwd", "backslash"),
    ("images/pan/", "must name a file"),
    (".", "session folder itself"),
    ("images/..", "session folder itself"),
    ("images/T01\x00.png", "NUL byte"),
    ("images/T01.png\n", "control character"),
    ("images/\x1b[31mred.png", "control character"),
])
def test_paths_leaving_the_folder_or_malformed_are_refused(sess, value, words):
    with pytest.raises(InputError) as e:
        resolve_inside(sess, value, **WHERE)
    msg = str(e.value)
    assert msg.startswith("sess/acquisitions.csv:7: pan: "), msg
    assert words in msg and "\n" not in msg


@pytest.mark.parametrize("value", ["", "   "])
def test_empty_is_refused(sess, value):
    with pytest.raises(InputError, match="sess/acquisitions.csv:7: pan: empty path"):
        resolve_inside(sess, value, **WHERE)


def test_refusal_touches_nothing(sess, monkeypatch):
    """The containment check happens before the file system is asked anything about the target."""
    touched = []

    def spy(name, real):
        def f(*a, **k):
            touched.append((name, a[:1]))
            return real(*a, **k)
        return f

    for name in ("stat", "lstat", "open", "access", "scandir", "listdir", "readlink"):
        monkeypatch.setattr(os, name, spy(name, getattr(os, name)))
    monkeypatch.setattr(builtins, "open", spy("builtins.open", builtins.open))
    for value in ("../outside/T05.png", "../../../../etc/passwd", "images/pan/T01.png", "a/../b.png"):
        try:
            resolve_inside(sess, value, **WHERE)
        except InputError:
            pass
    assert touched == []


def test_symlinks_placed_inside_are_followed(sess, tmp_path):
    # documented choice: only '..' written in a path is refused; a link the user made is their decision
    (sess / "ext").symlink_to(tmp_path / "outside", target_is_directory=True)
    (sess / "images" / "link.png").symlink_to(tmp_path / "outside" / "T05.png")
    p = resolve_inside(sess, "ext/T05.png", **WHERE)
    assert p == sess / "ext" / "T05.png" and p.read_bytes() == b"secret"
    assert resolve_inside(sess, "images/link.png", **WHERE).read_bytes() == b"secret"
    with pytest.raises(InputError, match="outside"):
        resolve_inside(sess, "ext/../../outside/T05.png", **WHERE)  # lexically outside, whatever ext is


def test_relative_root_stays_relative(sess, monkeypatch):
    monkeypatch.chdir(sess.parent)
    assert resolve_inside(Path("sess"), "x/../images/pan/T01.png", **WHERE) == Path("sess/images/pan/T01.png")
    with pytest.raises(InputError, match="outside"):
        resolve_inside(Path("sess"), "../sess2/a.png", **WHERE)


# ------------------------------------------------------------------------------------------ outputs


def test_output_that_is_an_input_is_refused(sess, tmp_path, monkeypatch):
    toml = sess / "session.toml"
    monkeypatch.chdir(tmp_path)
    for given in ("sess/session.toml", "sess/./session.toml", "sess/images/../session.toml", str(toml)):
        with pytest.raises(InputError) as e:
            check_output_path(given, inputs=[toml], what="--json")
        assert str(e.value).startswith(f"{given}: --json: is an input of this run"), str(e.value)


def test_symlink_and_hard_link_to_an_input_are_the_input(sess, tmp_path):
    toml = sess / "session.toml"
    (tmp_path / "sym.json").symlink_to(toml)
    os.link(toml, tmp_path / "hard.json")
    assert os.path.samefile(tmp_path / "hard.json", toml)
    for name in ("sym.json", "hard.json"):
        with pytest.raises(InputError, match="is an input of this run"):
            check_output_path(tmp_path / name, inputs=[toml])


def test_outputs_inside_or_around_an_input_folder_are_refused(sess, tmp_path):
    with pytest.raises(InputError, match="is inside the input folder"):
        check_output_path(sess / "report", inputs=[sess / "session.toml"], input_dirs=[sess], what="--out")
    with pytest.raises(InputError, match="is inside the input folder"):
        check_output_path(sess, inputs=[], input_dirs=[sess], what="--out")
    with pytest.raises(InputError, match="contains the input folder"):
        check_output_path(tmp_path, inputs=[], input_dirs=[sess], what="--out")
    with pytest.raises(InputError, match="is inside the input"):  # an input given as a folder
        check_output_path(sess / "images" / "out.png", inputs=[sess / "images"])
    (tmp_path / "reports").symlink_to(sess, target_is_directory=True)  # a link into the inputs
    with pytest.raises(InputError, match="is inside the input folder"):
        check_output_path(tmp_path / "reports" / "demo", inputs=[], input_dirs=[sess])


def test_unrelated_outputs_are_accepted(sess, tmp_path):
    # 'sess2' shares a prefix with 'sess' but is not inside it
    for out in (tmp_path / "sess2" / "report", tmp_path / "result.json", tmp_path / "sess.json"):
        assert check_output_path(out, inputs=[sess / "session.toml"], input_dirs=[sess]) == out
    existing = tmp_path / "old-result.json"
    existing.write_text("{}")
    assert check_output_path(existing, inputs=[sess / "session.toml"]) == existing
