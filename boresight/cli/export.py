"""``boresight export``: the camera mountings for URDF, ROS static tf, Kalibr and OpenCV."""

from __future__ import annotations

from .common import guard, load_result, output_argument

__all__ = ["add_parser", "FORMATS"]

#: ``boresight.formats.exports.FORMATS`` written out, so that the parser does not import numpy (a test checks it)
FORMATS = ("urdf", "ros-tf", "kalibr", "opencv")


def add_parser(subparsers):
    """Register ``boresight export`` on an argparse sub-parsers object (sets ``func``)."""
    p = subparsers.add_parser("export", help="export the camera mountings: URDF, ROS static tf, Kalibr, OpenCV")
    p.add_argument("result", metavar="RESULT", help="result.json, or a session folder (solved first)")
    p.add_argument("--format", required=True, choices=FORMATS)
    output_argument(p, "--out", kind="folder", required=True, metavar="DIR",
                    help="output folder (replaced atomically; only a folder boresight export wrote)")
    p.add_argument("--frame", choices=("body", "datum"), default="body",
                   help="the parent's axes: body = the AHRS's (default); datum = the airframe's body axes from the "
                        "session's reference marks ([[marks]]): each camera's M_cam_datum, and the AHRS as the child "
                        "imu_link (URDF, tf)")
    p.add_argument("--parent", help="ROS parent frame (the AHRS body, FLU; default: the body frame a session imported "
                                    "from a bag used, [ros] body_frame, else base_link)")

    def run(args):
        from pathlib import Path

        from ..formats.paths import check_folder_output, replacing_folder
        guard(args, inputs=[args.result], outputs={"--out": args.out})    # before any work
        check_folder_output(args.out, command="export", force=True, option="--out", force_flag=None)

        import warnings

        from ..formats.exports import ExportWarning, export, session_ros
        result = load_result(args.result)     # a session folder is solved first (result.json has its intrinsics)
        with warnings.catch_warnings(record=True) as caught, \
                replacing_folder(args.out, command="export", force=True, option="--out", force_flag=None) as tmp:
            warnings.simplefilter("always", ExportWarning)
            ros = session_ros(args.result)
            parent = args.parent or ros.get("body_frame") or "base_link"
            paths = export(result, args.format, tmp, parent=parent, image_topics=ros.get("image_topics"),
                           frame=args.frame)
        for w in caught:
            print(f"warning: {w.message}")
        for path in paths:          # a refused export leaves nothing behind: the folder appears whole or not at all
            print(f"wrote {Path(args.out) / Path(path).relative_to(tmp)}")
    p.set_defaults(func=run)
    return p
