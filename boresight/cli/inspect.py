"""``boresight inspect``: what each file is and what this tool would make of it, before a session is built."""

from __future__ import annotations

from .common import guard, output_argument

__all__ = ["add_parser"]


def add_parser(sub):
    """Register ``boresight inspect`` on an argparse sub-parsers object (sets ``func``)."""
    p = sub.add_parser("inspect", help="what a GNSS log, AHRS export, intrinsics, image or bag is, and whether it "
                                       "is usable",
                       description="Summarises each FILE: an NMEA 0183 log or RTKLIB .pos (epochs, times, fix "
                                   "qualities, sigma, skipped lines, usable as RTK and why), an AHRS .csv (rate, "
                                   "gaps, angle ranges), an intrinsics .yaml (size, model), an image (size, "
                                   "depth) or a ROS bag (topics, types, counts). Exit code 0 when every file "
                                   "could be read (an unusable one says why); 2 naming a file of no known "
                                   "format.")
    p.add_argument("files", nargs="+", metavar="FILE", help="files (or ROS 2 bag folders) to inspect")
    output_argument(p, "--json", kind="file", metavar="OUT",
                    help="write the summaries (schema boresight.inspect/1) here")

    def run(args):
        guard(args, inputs=list(args.files), outputs={"--json": args.json})   # before any work
        import json

        from ..formats.inspect import format_inspect, inspect_files
        from ..formats.output import atomic_write_text
        doc = inspect_files(args.files)
        print(format_inspect(doc))
        if args.json:
            atomic_write_text(args.json, json.dumps(doc, indent=1, allow_nan=False) + "\n")
    p.set_defaults(func=run)
    return p
