"""Paths named by input files stay inside the session folder; outputs never overwrite the inputs.

``resolve_inside(root, value, file=, line=, field=)`` turns a path written in ``session.toml`` or
``acquisitions.csv`` into a path under ``root``. The check is *lexical* and done before the file system
is touched: the value is joined to ``root`` and normalised with ``os.path.normpath``, and must still lie
under ``root``, so ``../outside/T05.png`` or ``../../../../etc/passwd`` is refused without the target
ever being opened or stat-ed; ``a/../b.png`` (which stays inside) is accepted and becomes ``b.png``.
Symbolic links are *not* resolved for this check: a link the user placed inside the session folder is
their choice and is followed when the file is read, even if it points elsewhere (only ``..`` written in
a path is refused). Also refused: an empty value, an absolute path (``/x``, ``C:/x``, ``//server/x``),
a NUL byte or other control character, a backslash (``images\\a.png``: write ``/``, the separator that
works everywhere; a backslash is a file-name character on Linux and a separator on Windows, so such a
session would not mean the same file on both), a trailing ``/`` (a folder, not a file) and a path that
is the session folder itself. The refusal is one line naming the session file, line and key.

``check_output_path(path, inputs=, input_dirs=, what=)`` refuses an output that is an input of the run
or lies inside one (``os.path.realpath`` comparison, symlinks followed but never round a loop, plus
``os.path.samefile`` for an existing output, so a hard link to an input counts as the input), or that
overlaps an input folder (is it, inside it, or contains it). The message names the path as the user gave it.

**The one output guard** of every command: ``check_outputs(inputs=[...], outputs={"--json": path, ...},
command="compare")``, called at the top of every ``boresight`` sub-command before anything heavy is read.
``inputs`` are every file and folder the run reads (a session folder, a bag, an intrinsics YAML, a
result.json), resolved through symbolic links; ``outputs`` maps each output option, as the user types it
(``--json``, ``--out``, ``--report``, ``OUT``), to its path (``None``: not given). An output is refused
when it *is* an input (same resolved path, or the same file through a hard link), lies *inside* an input
folder, or *contains* an input; two outputs may not overlap either. Every input passes the input door's
look (``formats.textfile.input_problem``): a symlink loop, a dangling link, a FIFO, socket or device is
refused (reading one would block, never end or say "not found"); a missing input is left to its reader. Every refusal
is one line of the same form, ``<option> <path>: ... (an output must never be, lie inside or contain an
input)``. An output that could not be written (below a regular file, in a folder without write permission)
is refused too, before the work and not after it.

**Folder outputs** (``simulate OUT``, ``import-rosbag OUT``, ``export --out``) are written through
``replacing_folder(out, command=, force=, option=, names=)``: a context manager that yields a fresh
temporary sibling folder to write into and, when the block succeeds, writes the marker file
``.boresight-output`` (JSON: the command, the software version and the entries it wrote) into it and
swaps it in place of ``out`` by renames (the old folder moved aside, the new one moved in, the old one
removed; put back on failure). A failure inside the block removes the temporary folder and leaves ``out``
untouched. An existing non-empty ``out`` is replaced only with ``force`` (commands without a ``--force``
flag pass ``force_flag=None``: they replace their own folder), never when its marker names another
command, and never when it holds, among the entries the marker does not list (all of them without a
marker), one of the ``names`` the command writes (a real session's session.toml, images, ...): what
boresight did not write is the user's, and is moved over into the new folder unchanged.
``check_folder_output`` is those refusals alone, called before any work (and by commands that write into
a folder by other means: ``report --out``, ``plan --report``, ``batch --out``, which then mark it with
``write_marker``).
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import stat
import tempfile
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path

from ..errors import InputError, quoted
from .textfile import input_problem

__all__ = ["resolve_inside", "check_output_path", "check_outputs", "check_folder_output", "replacing_folder",
           "write_marker", "read_marker", "MARKER", "GUARD_RULE"]

MARKER = ".boresight-output"
GUARD_RULE = "an output must never be, lie inside or contain an input"

_CONTROL = re.compile(r"[\x00-\x1f\x7f]")
_DRIVE = re.compile(r"[A-Za-z]:")


def resolve_inside(root: str | Path, value: str, *, file: str | Path | None, line: int | None = None,
                   field: str | None = None) -> Path:
    """``root / value`` with ``..`` normalised away, or InputError if it would leave ``root`` (see the
    module docstring). Nothing is opened or stat-ed."""
    def refuse(why):
        return InputError(f"{quoted(value)} {why}", file=file, line=line, field=field)

    if not isinstance(value, str) or not value.strip():
        raise InputError("empty path", file=file, line=line, field=field)
    if "\x00" in value:
        raise refuse("contains a NUL byte")
    if _CONTROL.search(value):
        raise refuse("contains a control character")
    if "\\" in value:
        raise refuse("contains a backslash: write paths with '/' (relative to the session folder)")
    if value.startswith("/") or _DRIVE.match(value) or os.path.isabs(value):
        raise refuse("is an absolute path: paths are relative to the session folder")
    if value.endswith("/"):
        raise refuse("ends with '/': it must name a file, not a folder")
    base = os.path.normpath(os.path.abspath(os.fspath(root)))
    joined = os.path.normpath(os.path.join(base, value))
    if joined == base:
        raise refuse("names the session folder itself, not a file in it")
    if os.path.commonpath([base, joined]) != base:
        raise refuse("is outside the session folder ('..' may not leave it)")
    return Path(root) / os.path.relpath(joined, base)


def _inside(child: Path, parent: Path) -> bool:
    return child == parent or parent in child.parents


def check_output_path(path: str | Path, *, inputs: Iterable[str | Path],
                      input_dirs: Iterable[str | Path] = (), what: str = "output") -> Path:
    """Refuse (InputError naming ``path`` as given) an output that is, or is inside, any of ``inputs``
    (files or folders; hard links count), or that is inside or contains any of ``input_dirs``.
    Returns ``path`` as a Path."""
    shown = os.fspath(path)  # as the user wrote it (Path would drop a './')
    given = Path(path)
    out = _real(given)
    exists = os.path.lexists(given)

    def refuse(why, other):
        return InputError(f"{why} {other} ({GUARD_RULE})",
                          file=shown, field=what)

    for inp in inputs:
        ip = Path(inp)
        res = _real(ip)
        if out == res or (exists and ip.exists() and _samefile(given, ip)):
            raise refuse("is an input of this run:", ip)
        if _inside(out, res):
            raise refuse("is inside the input", ip)
    for d in input_dirs:
        dp = Path(d)
        res = _real(dp)
        if _inside(out, res):
            raise refuse("is inside the input folder", dp)
        if _inside(res, out):
            raise refuse("contains the input folder", dp)
    return given


def _samefile(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


# ----------------------------------------------------------------------------------------- the guard

def _real(p: str | Path) -> Path:
    """``p`` with its symbolic links resolved (``os.path.realpath``: a loop is left as it is, never raises)."""
    return Path(os.path.realpath(p))


def check_outputs(*, inputs: Iterable[str | Path | None], outputs: Mapping[str, str | Path | None],
                  command: str) -> dict[str, Path]:
    """The one output guard (module docstring): refuse, with one ``InputError`` naming the option and
    the path as given, an output that is an input of the run, lies inside one, contains one, or overlaps
    another output; and an input that exists but is neither a regular file nor a folder (a FIFO, ...).

    Parameters
    ----------
    inputs : iterable of path or None
        Every file and folder the run reads (None entries are skipped). Paths that do not exist are still
        compared (the reader refuses them later).
    outputs : mapping of str to path or None
        ``{option as typed: path}``; None: the option was not given.
    command : str
        The sub-command (``"compare"``), named in no message but kept for symmetry with the folder helpers.

    Returns
    -------
    dict of str to Path
        The outputs that were given, as Paths.
    """
    del command
    ins = []
    for inp in inputs:
        if inp is None:
            continue
        ip = Path(inp)
        problem = input_problem(ip)                     # the input door's look: a loop, a FIFO, a device...
        if problem:
            raise InputError(f"{problem}, not a regular file or a folder: refused as an input", file=os.fspath(inp))
        st = _stat(ip)
        ins.append((os.fspath(inp), _real(ip), st))
        if st is not None and stat.S_ISDIR(st.st_mode):   # links inside an input folder: their targets are read too
            ins += [(f"{os.fspath(inp)} (via the link {link})", target, _stat(target))
                    for link, target in _links_inside(ip)]
    given = {opt: Path(p) for opt, p in outputs.items() if p is not None and os.fspath(p) != ""}
    seen = []
    for opt, out in given.items():
        shown = os.fspath(outputs[opt])
        res = _real(out)
        try:
            ost = os.stat(out)
        except (OSError, ValueError):
            ost = None

        def refuse(why, _opt=opt, _shown=shown):
            return InputError(f"{why} ({GUARD_RULE})", file=_shown, field=_opt)

        for text, ires, ist in ins:
            same_file = ost is not None and ist is not None and (ost.st_dev, ost.st_ino) == (ist.st_dev, ist.st_ino)
            if res == ires or same_file:
                raise refuse(f"is an input of this run ({text})")
            if _inside(res, ires):
                raise refuse(f"lies inside the input {text}")
            if _inside(ires, res):
                raise refuse(f"contains the input {text}")
        for other_opt, other_res in seen:
            if _inside(res, other_res) or _inside(other_res, res):
                raise refuse(f"overlaps the output of {other_opt}")
        seen.append((opt, res))
        _check_writable(out, shown, opt)
    return given


def _check_writable(out: Path, shown: str, option: str) -> None:
    """An output the run could not write, refused before the work rather than after it: its nearest existing
    ancestor (the folders below it are made) must be a folder this process may write in."""
    anc = out.absolute().parent
    while not os.path.lexists(anc) and anc != anc.parent:
        anc = anc.parent
    if not anc.is_dir():
        raise InputError(f"cannot be written: {anc} is a file, not a folder", file=shown, field=option)
    if not os.access(anc, os.W_OK | os.X_OK):
        raise InputError(f"cannot be written: no permission to write in {anc}", file=shown, field=option)


def _stat(p: Path):
    try:
        return os.stat(p)
    except (OSError, ValueError):
        return None


def _links_inside(folder: Path, max_entries: int = 100_000) -> list[tuple[str, Path]]:
    """(link as found, its resolved target) of the symbolic links under ``folder`` (not followed while
    walking; at most ``max_entries`` entries looked at)."""
    found, stack, seen = [], [folder], 0
    while stack and seen < max_entries:
        try:
            with os.scandir(stack.pop()) as it:
                for e in it:
                    seen += 1
                    if e.is_symlink():
                        found.append((e.path, _real(e.path)))
                    elif e.is_dir(follow_symlinks=False):
                        stack.append(e.path)
        except OSError:
            continue
    return found


# ----------------------------------------------------------------------------------------- folders

def read_marker(folder: str | Path) -> dict | None:
    """The marker of a folder boresight wrote (``{"command", "version", "entries"}``), or None."""
    p = Path(folder) / MARKER
    try:
        if not p.is_file() or p.stat().st_size > 1_000_000:
            return None
        d = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(d, dict) or not isinstance(d.get("command"), str):
        return None
    return d


def write_marker(folder: str | Path, *, command: str, keep: Iterable[str] = ()) -> None:
    """Mark ``folder`` as written by ``boresight <command>`` (its entries listed, but those of ``keep``: the
    user's, which the command did not write), atomically."""
    from .. import __version__
    from .output import atomic_write_text
    folder, keep = Path(folder), set(keep)
    entries = sorted(e.name for e in folder.iterdir() if e.name != MARKER and not e.name.startswith(f".{MARKER}")
                     and e.name not in keep)
    atomic_write_text(folder / MARKER, json.dumps({"command": command, "version": __version__,
                                                   "entries": entries}, indent=1) + "\n")


def _refuse_folder(shown, option, why):
    return InputError(why, file=shown, field=option)


def _foreign(p: Path, marker: dict | None) -> list[str]:
    """The entries of ``p`` its marker does not list (all of them without a marker)."""
    ours = set((marker or {}).get("entries") or [])
    return sorted(e.name for e in p.iterdir() if e.name != MARKER and e.name not in ours)


def check_folder_output(out: str | Path, *, command: str, force: bool, option: str = "OUT",
                        force_flag: str | None = "--force", names: Iterable[str] = ()) -> list[str]:
    """Refuse (InputError naming ``option`` and ``out`` as given) an output folder the command may not
    write: a file; a non-empty folder without ``force`` (when the command has a ``force_flag``); a folder
    another command wrote (its marker); a folder holding, among the entries the marker of this command
    does not list, one of the ``names`` the command writes. Returns those other entries (the user's:
    kept as they are)."""
    shown, p = os.fspath(out), Path(out)
    if os.path.lexists(p) and not p.is_dir():
        raise _refuse_folder(shown, option, "exists and is not a folder")
    if not p.is_dir() or not any(p.iterdir()):
        return []
    if force_flag is not None and not force:
        raise _refuse_folder(shown, option, f"exists and is not empty (give {force_flag} to replace a folder "
                                            f"boresight {command} wrote)")
    marker = read_marker(p)
    if marker is not None and marker.get("command") != command:
        raise _refuse_folder(shown, option, f"was written by boresight {marker['command']}, not by boresight "
                                            f"{command}: never replaced")
    foreign = _foreign(p, marker)
    clash = sorted(set(foreign) & set(names))
    if clash:
        raise _refuse_folder(shown, option, f"holds {', '.join(clash[:5])}, which boresight {command} did not "
                                            "write: never replaced (move it away or choose another folder)")
    return foreign


@contextlib.contextmanager
def replacing_folder(out: str | Path, *, command: str, force: bool, option: str = "OUT",
                     force_flag: str | None = "--force", names: Iterable[str] = ()) -> Iterator[Path]:
    """Write a folder output atomically (module docstring): yields a temporary sibling folder; on success
    it is marked and swapped in place of ``out`` (entries the command did not write are moved over and
    kept); on any failure it is removed and ``out`` is untouched. Refusals: :func:`check_folder_output`."""
    shown = os.fspath(out)
    check_folder_output(out, command=command, force=force, option=option, force_flag=force_flag, names=names)
    target = _real(out) if Path(out).is_symlink() else Path(os.path.abspath(out))
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp"))
    try:
        os.chmod(tmp, 0o777 & ~_umask())
        yield tmp
        write_marker(tmp, command=command)
        keep = _foreign(target, read_marker(target)) if target.is_dir() else []
        clash = sorted(set(keep) & {e.name for e in tmp.iterdir()})
        if clash:
            raise _refuse_folder(shown, option, f"holds {', '.join(clash[:5])}, which boresight {command} did not "
                                                "write: never replaced (move it away or choose another folder)")
        _swap(tmp, target, keep)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m


def _move(names, src: Path, dst: Path) -> None:
    moved = []
    try:
        for n in names:
            os.rename(src / n, dst / n)
            moved.append(n)
    except BaseException:
        for n in moved:
            os.rename(dst / n, src / n)
        raise


def _swap(new: Path, target: Path, keep: list[str]) -> None:
    """Put ``new`` at ``target`` by renames, the entries ``keep`` of an old ``target`` moved into it; the
    old ``target`` is moved aside first and everything is put back on failure."""
    if not os.path.lexists(target):
        os.rename(new, target)
        return
    _move(keep, target, new)
    old = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}.", suffix=".old"))
    os.rmdir(old)
    try:
        os.rename(target, old)
    except BaseException:
        _move(keep, new, target)
        raise
    try:
        os.rename(new, target)
    except BaseException:
        os.rename(old, target)
        _move(keep, new, target)
        raise
    shutil.rmtree(old, ignore_errors=True)
