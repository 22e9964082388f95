"""The one adapter between watch and :mod:`boresight.estimate.verdict`: the requirements watch judges against
(session.toml's with the ``--require-*`` overrides), a solve's result judged against them, and a camera
verdict in the words of status.json and of the terminal lines."""

from __future__ import annotations

from ..estimate.verdict import failed_checks_text, override_requirements, requirements_stated, with_requirements

__all__ = ["requirements", "judged", "stated", "failing_text", "verdict_word"]


def requirements(session_requirements, overrides: dict | None = None):
    """The RequirementsSpec of session.toml with the ``--require-*`` overrides ({requirement key: value});
    a bad value raises ``InputError`` naming its option."""
    return override_requirements(session_requirements, **(overrides or {}))


def judged(result, overrides: dict | None = None):
    """The SessionResult ``result`` judged against its session's requirements with the overrides."""
    return with_requirements(result, **(overrides or {}))


def stated(req) -> bool:
    """True when at least one requirement is stated (watch never says done without one)."""
    return requirements_stated(req)


def failing_text(verdict: dict) -> str:
    """The failing checks of a camera verdict (result.json's) in words, '; '-joined."""
    return failed_checks_text(verdict)


def verdict_word(verdict: dict | None) -> str:
    """A camera verdict in one word or two: "not solved" (None), "no requirement", "pass" or "fail"."""
    if verdict is None:
        return "not solved"
    return "no requirement" if verdict["pass"] is None else "pass" if verdict["pass"] else "fail"
