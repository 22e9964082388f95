"""The ``--require-*`` options of ``boresight solve`` and ``boresight report``: one per requirement key of
:class:`~boresight.formats.session_spec.RequirementsSpec` (its doc, unit and kind), stored as
``require_<key>``; the values are checked by :func:`boresight.estimate.verdict.override_requirements`."""

from __future__ import annotations

import dataclasses

from ..estimate.verdict import cli_option
from ..formats.session_spec import RequirementsSpec
from .numbers import spec_number

__all__ = ["add_requirement_options", "requirement_overrides"]


def add_requirement_options(parser) -> None:
    """Register one ``--require-<key>`` option per requirement key on the argparse ``parser``."""
    for f in dataclasses.fields(RequirementsSpec):
        m = f.metadata
        kw = {"dest": f"require_{f.name}", "default": None,
              "help": f"{m['doc']}" + (f" ({m['unit']})" if m["unit"] else "") + "; "
                      "overrides session.toml [requirements]"}
        if m["kind"] == "triple":
            kw.update(nargs=3, type=spec_number(RequirementsSpec, f.name), metavar=("Y", "P", "R"))
        else:
            kw.update(type=spec_number(RequirementsSpec, f.name), metavar="N" if m["kind"] == "integer" else "X")
        parser.add_argument(cli_option(f.name), **kw)


def requirement_overrides(args) -> dict:
    """``{key: value}`` of the ``--require-*`` options given on the command line."""
    return {f.name: getattr(args, f"require_{f.name}") for f in dataclasses.fields(RequirementsSpec)
            if getattr(args, f"require_{f.name}", None) is not None}
