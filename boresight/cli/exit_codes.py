"""The exit codes of every command, stated once (``boresight`` itself, ``solve``, ``report``, ``batch``, ``watch``)
for their ``--help`` and the README: 0 done; 1 ``batch``: sessions not reported; 2 bad input or a refused solve;
3 a stated requirement failed (``watch --timeout``: not met in time); 130 interrupted."""

from __future__ import annotations

__all__ = ["DONE", "FAILED_RUN", "BAD_INPUT", "REQUIREMENT_FAILED", "INTERRUPTED", "EXIT_HELP", "EXIT_ZERO_HELP",
           "add_exit_zero", "verdict_exit"]

DONE, FAILED_RUN, BAD_INPUT, REQUIREMENT_FAILED, INTERRUPTED = 0, 1, 2, 3, 130

EXIT_HELP = ("Exit codes: 0 done and no stated requirement failed; 3 a stated requirement failed (verdict FAIL); "
             "2 bad input")
EXIT_ZERO_HELP = ("exit 0 even when a stated requirement failed (for those who only render: the verdict is still "
                  "printed and written)")


def add_exit_zero(p) -> None:
    """The ``--exit-zero`` option."""
    p.add_argument("--exit-zero", action="store_true", help=EXIT_ZERO_HELP)


def verdict_exit(verdict_pass, args) -> None:
    """Raise ``SystemExit(3)`` when the session's ``verdict.pass`` is false, unless ``--exit-zero``."""
    if verdict_pass is False and not getattr(args, "exit_zero", False):
        raise SystemExit(REQUIREMENT_FAILED)
