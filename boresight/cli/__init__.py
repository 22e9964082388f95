"""Command line: ``boresight COMMAND ...``, one module per sub-command.

Each sub-command module has an ``add_parser(subparsers)`` that registers it and sets ``func``. Building the
parser imports nothing heavy (numpy, scipy, pandas, matplotlib, OpenCV, papermill, rosbags): the modules the
sub-commands need are imported inside their ``func``, deliberately, so that ``boresight --help`` and
``boresight solve --help`` start in a fraction of a second (``benchmarks/bench_cli_startup.py``). The few
names a parser needs from a library module (``export --format`` choices, ``import-rosbag --imu-frame`` choices,
the ``simulate`` presets) are written out in the CLI module and a test checks them against the library's.
The parsers import only ``boresight.errors``, ``boresight.estimate.verdict`` (the ``--require-*`` option names,
through ``cli.requirements``) and ``boresight.formats.session_spec``: these must stay free of numpy at module level
(``tests/test_cli_help.py::test_parsers_import_no_heavy_library``); every other import of a sub-command is
deliberately inside its ``func``.
Bad input (``InputError``) and refused solves (``SolveError``) print one line on stderr and exit 2.
"""

from __future__ import annotations

import argparse
import sys

from .. import __version__
from ..errors import InputError, SolveError
from . import batch, calibrate, combine, compare, export, import_rosbag, inspect, plan, report, simulate, solve, watch
from .exit_codes import BAD_INPUT, DONE, INTERRUPTED
from .numbers import NumberError
from .table import format_table

__all__ = ["main", "build_parser", "format_table", "COMMANDS", "DESCRIPTION"]

COMMANDS = (simulate, solve, plan, report, batch, compare, combine, calibrate, import_rosbag, export, watch, inspect)

DESCRIPTION = ("How each electro-optical camera of an aircraft is rotated with respect to its AHRS, with an "
               "honest 1-sigma: static boresighting with RTK GPS target positions and the q-method.")
EPILOG = "Run 'boresight COMMAND --help' for the options of one command."


class OptionError(InputError):
    """A numeric option's value refused by its :class:`~boresight.cli.numbers.Number` (``prog``: the command)."""

    def __init__(self, message: str, *, field: str, prog: str):
        super().__init__(message, field=field)
        self.prog = prog


class _CommandParser(argparse.ArgumentParser):
    """A sub-command's parser: an option it does not know (``solve S --jsn x``) is reported with its own usage,
    not the top-level one (argparse hands a sub-parser's leftovers to the top-level parser otherwise); a
    refused number (:mod:`boresight.cli.numbers`) is one line naming the option, without the usage."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **{**kw, "exit_on_error": False})

    def parse_known_args(self, args=None, namespace=None):
        try:
            namespace, extra = super().parse_known_args(args, namespace)
        except argparse.ArgumentError as err:
            if isinstance(err.__context__, NumberError):
                raise OptionError(str(err.__context__), field=err.argument_name, prog=self.prog) from None
            self.error(str(err))
        if extra:
            self.error(f"unrecognized arguments: {' '.join(extra)}")
        return namespace, extra


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every sub-command registered (its sub-parsers in ``parser.commands``)."""
    parser = argparse.ArgumentParser(prog="boresight", description=DESCRIPTION, epilog=EPILOG)
    parser.add_argument("--version", action="version", version=f"boresight {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_CommandParser)
    for command in COMMANDS:
        command.add_parser(sub)
    parser.commands = dict(sub.choices)
    return parser


def main(argv=None) -> int:
    import warnings

    try:
        args = build_parser().parse_args(argv)
    except OptionError as err:
        print(f"{err.prog}: error: {err}", file=sys.stderr)
        return BAD_INPUT
    with warnings.catch_warnings():
        # the library's own warnings (NMEA precision, JPEG frames, export limits) as one line each; numerical
        # RuntimeWarnings of numpy are not for the user's terminal (a real failure raises)
        warnings.simplefilter("ignore", RuntimeWarning)
        warnings.showwarning = lambda msg, cat, *a, **k: print(f"boresight {args.command}: warning: {msg}",
                                                               file=sys.stderr)
        return _run(args)


def _run(args) -> int:
    try:
        args.func(args)
    except (InputError, SolveError) as err:
        print(f"boresight {args.command}: error: {err}", file=sys.stderr)
        return BAD_INPUT
    except OSError as err:  # a file that cannot be written (permissions, full disk): no traceback
        where = f"{err.filename}: " if err.filename else ""
        print(f"boresight {args.command}: error: {where}{err.strerror or err}", file=sys.stderr)
        return BAD_INPUT
    except KeyboardInterrupt:
        print(f"boresight {args.command}: interrupted", file=sys.stderr)
        return INTERRUPTED
    return DONE


if __name__ == "__main__":
    sys.exit(main())
