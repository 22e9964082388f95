"""Shared by the sub-commands: the one ``load_result`` (a session folder solved first, else a result.json
read); the output options, marked for the output guard (``formats.paths.check_outputs``), and the guard call
at the top of every ``run``; the one-line error of a failed report."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import InputError
from .exit_codes import BAD_INPUT

__all__ = ["load_result", "report_error", "output_argument", "deprecated_alias", "guard", "session_folder",
           "OUTPUT_KINDS"]

OUTPUT_KINDS = ("file", "folder")


def load_result(path, *, mc_trials: int = 0) -> dict:
    """A result.json dict from ``path``: a session folder (it holds ``session.toml``: solved here, with
    ``mc_trials`` Monte Carlo trials), a report folder holding a ``result.json``, or a result.json file
    (read by :func:`boresight.formats.result_json.read_result_json`)."""
    from ..formats.result_json import read_result_json
    p = Path(path)
    if p.is_dir() and (p / "session.toml").exists():
        from ..estimate.pipeline import solve_session
        from ..estimate.serialise import result_dict
        return result_dict(solve_session(p, mc_trials=mc_trials))
    if p.is_dir() and (p / "result.json").is_file():
        return read_result_json(p / "result.json")
    if p.is_dir():
        raise InputError("neither a session folder (no session.toml) nor a report folder (no result.json)",
                         file=p)
    if not p.exists():
        raise InputError("neither a session folder nor a result.json: not found", file=p)
    return read_result_json(p)


def report_error(args, err) -> SystemExit:
    print(f"boresight {args.command}: error: {err}", file=sys.stderr)
    return SystemExit(BAD_INPUT)


def deprecated_alias(parser, old: str, new: str, **kw) -> None:
    """``old``, a renamed option's spelling kept for one release: hidden from ``--help``, it sets ``new``'s
    value and warns on stderr (``kw``: the option's ``nargs``, ``type``, as ``new``'s)."""
    import argparse

    class Renamed(argparse.Action):
        def __call__(self, p, namespace, values, option_string=None):
            print(f"{p.prog}: warning: {old} is deprecated, use {new} (the old spelling goes in the next "
                  "release)", file=sys.stderr)
            setattr(namespace, self.dest, values)

    parser.add_argument(old, dest=new.lstrip("-").replace("-", "_"), action=Renamed, help=argparse.SUPPRESS, **kw)


def output_argument(parser, *flags, kind: str, **kw):
    """``parser.add_argument(*flags, **kw)`` for an output (``kind`` "file" or "folder"); the action is
    marked (``boresight_output``) so that tests/test_output_guard.py finds every output of every command."""
    if kind not in OUTPUT_KINDS:
        raise ValueError(kind)
    action = parser.add_argument(*flags, **kw)
    action.boresight_output = kind
    return action


def session_folder(path):
    """The folder of a session given as a folder or as its session.toml (None stays None)."""
    if path is None:
        return None
    p = Path(path)
    return p.parent if p.is_file() else p


def guard(args, *, inputs, outputs: dict) -> dict:
    """The output guard of ``boresight <args.command>`` (``formats.paths.check_outputs``): call it first."""
    from ..formats.paths import check_outputs
    return check_outputs(inputs=list(inputs), outputs=outputs, command=args.command)
