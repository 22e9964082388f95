"""``boresight calibrate-intrinsics``: a camera's intrinsics from planar-pattern images."""

from __future__ import annotations

from .common import guard, output_argument
from .numbers import integer, real

__all__ = ["add_parser"]


def add_parser(sub):
    p = sub.add_parser("calibrate-intrinsics", help="calibrate a camera's intrinsics from planar-pattern images")
    p.add_argument("images", nargs="+", help="images of the pattern")
    p.add_argument("--pattern", required=True, choices=("chessboard", "charuco", "circles", "acircles"))
    p.add_argument("--cols", type=integer(2, 1000), required=True,
                   help="inner corners (chessboard), squares (charuco) or circles per row")
    p.add_argument("--rows", type=integer(2, 1000), required=True)
    p.add_argument("--spacing-mm", type=real(0.01, 10_000, unit="mm"), required=True,
                   help="square size or circle spacing (mm)")
    p.add_argument("--marker-mm", type=real(0.01, 10_000, unit="mm"),
                   help="ChArUco marker size (default 0.75 of the square)")
    p.add_argument("--aruco-dict", default="DICT_5X5_100", help="ChArUco dictionary (default DICT_5X5_100)")
    p.add_argument("--fix-aspect-ratio", action="store_true")
    p.add_argument("--fix-principal-point", action="store_true")
    p.add_argument("--zero-tangent", action="store_true")
    p.add_argument("--fix-k3", action="store_true")
    output_argument(p, "--out", kind="file", required=True, help="output intrinsics YAML, e.g. intrinsics/CAM.yaml")

    def run(args):
        guard(args, inputs=args.images, outputs={"--out": args.out})      # before any work: never an input
        from ..image.calibrate import calibrate_intrinsics, write_calibration
        res = calibrate_intrinsics(args.images, args.pattern, args.cols, args.rows, args.spacing_mm,
                                   fix_aspect_ratio=args.fix_aspect_ratio,
                                   fix_principal_point=args.fix_principal_point, zero_tangent=args.zero_tangent,
                                   fix_k3=args.fix_k3, marker_mm=args.marker_mm, aruco_dict=args.aruco_dict)
        for path, reason in res.rejected:
            print(f"not used: {path}: {reason}")
        write_calibration(args.out, res, description=f"{args.pattern} {args.cols}x{args.rows} {args.spacing_mm} mm")
        K, s = res.intrinsics.K, res.sigma
        print(f"{len(res.used)} of {len(args.images)} images used; rms reprojection error {res.rms_px:.3f} px")
        print(f"fx {K[0, 0]:.2f} +- {s['fx']:.2f}  fy {K[1, 1]:.2f} +- {s['fy']:.2f}  "
              f"cx {K[0, 2]:.2f} +- {s['cx']:.2f}  cy {K[1, 2]:.2f} +- {s['cy']:.2f} px")
        print("k1 k2 p1 p2 k3 " + " ".join(f"{d:.5f}" for d in res.intrinsics.dist))
        print(f"wrote {args.out}")
    p.set_defaults(func=run)
