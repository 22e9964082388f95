"""The exit codes of ``solve``, ``report`` and ``batch``, stated once for their ``--help`` and the README."""

from __future__ import annotations

__all__ = ["DONE", "FAILED_RUN", "BAD_INPUT", "REQUIREMENT_FAILED", "EXIT_HELP", "EXIT_ZERO_HELP",
           "add_exit_zero", "verdict_exit"]

DONE, FAILED_RUN, BAD_INPUT, REQUIREMENT_FAILED = 0, 1, 2, 3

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
