"""Command line: ``python -m dcc.data CMD ...``.

    mobius -o vol.nrrd [--raw]                       the paper's 64x64x32 volume
    sphere|torus -o f.nrrd [--size N] [--spacing H] [--oblique] [--raw]
    png in.nrrd out.png [--background R G B] [--alpha]
    camera                                           Fig. 2 inputs for mobius, as flags
    seeds VOL.nrrd -n N -o ipos.nrrd [--seed S] [--margin M] [--double] [--raw]
                                                     N random positions (sizes 3 N) in VOL
    points POS.nrrd -o out.ply|out.png [--size W H] [--eye X Y Z] [--at X Y Z]
           [--up X Y Z] [--fov DEG] [--radius R]     positions as a PLY cloud or a picture

Bad arguments or unreadable files give one line on stderr and exit status 1;
notes (e.g. an empty point list) go to stderr as "dcc.data: note: ..." with status 0.
"""

from __future__ import annotations

import argparse
import sys
import zlib
from collections.abc import Sequence
from dataclasses import asdict

import nrrd

from . import png, points, synth

PROG = "dcc.data"


class _Parser(argparse.ArgumentParser):
    """argparse that reports errors as one line and exit status 1."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise SystemExit(_fail(message))


def _fail(message: str) -> int:
    """Print a one-line error and return the exit status."""
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return 1


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 5:
        raise argparse.ArgumentTypeError(f"size must be an integer >= 5, got {text}")
    return value


def _positive_float(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return value


def _count(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"need at least one point, got {text}")
    return value


def _margin(text: str) -> float:
    value = float(text)
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"margin must be >= 0, got {text}")
    return value


def _pixels(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"image size must be a positive integer, got {text}")
    return value


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog=f"python -m {PROG}", description="synthetic volumes, PNG conversion and particle positions for dcc"
    )
    sub = parser.add_subparsers(dest="cmd", required=True, parser_class=_Parser)
    mob = sub.add_parser("mobius", help="Möbius strip with seven blobs (64x64x32)")
    mob.add_argument("-o", "--output", required=True)
    mob.add_argument("--raw", action="store_true", help="raw encoding instead of gzip")
    for name in ("sphere", "torus"):
        p = sub.add_parser(name, help=f"analytic {name} distance volume")
        p.add_argument("-o", "--output", required=True)
        p.add_argument("--size", type=_positive_int, default=40, help="samples per axis (torus: half along z)")
        p.add_argument("--spacing", type=_positive_float, default=0.05)
        p.add_argument("--oblique", action="store_true", help="rotated, anisotropic grid")
        p.add_argument("--raw", action="store_true")
    conv = sub.add_parser("png", help="rgba (or gray) NRRD image to PNG")
    conv.add_argument("input")
    conv.add_argument("output")
    conv.add_argument("--background", type=float, nargs=3, metavar=("R", "G", "B"))
    conv.add_argument("--alpha", action="store_true", help="write RGBA instead of compositing")
    sub.add_parser("camera", help="print the Fig. 2 inputs that frame the Möbius volume")
    seeds = sub.add_parser("seeds", help="uniform random positions inside a volume's domain")
    seeds.add_argument("volume", help="3-D scalar or vector NRRD")
    seeds.add_argument("-n", type=_count, required=True, help="number of positions")
    seeds.add_argument("-o", "--output", required=True)
    seeds.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    seeds.add_argument("--margin", type=_margin, default=points.DEFAULT_MARGIN,
                       help="distance from the first/last sample, in index units (default 2)")
    seeds.add_argument("--double", action="store_true", help="float64 instead of float32")
    seeds.add_argument("--raw", action="store_true")
    pic = sub.add_parser("points", help="position list (sizes 3 N) to a PLY point cloud or a PNG picture")
    pic.add_argument("input")
    pic.add_argument("-o", "--output", required=True, help="ending in .ply or .png")
    pic.add_argument("--size", type=_pixels, nargs=2, default=(512, 512), metavar=("W", "H"))
    pic.add_argument("--eye", type=float, nargs=3, metavar=("X", "Y", "Z"))
    pic.add_argument("--at", type=float, nargs=3, metavar=("X", "Y", "Z"), help="default: the centroid")
    pic.add_argument("--up", type=float, nargs=3, metavar=("X", "Y", "Z"), help="default: +z")
    pic.add_argument("--fov", type=float, default=30.0, help="vertical field of view, degrees")
    pic.add_argument("--radius", type=_positive_float, help="disc radius, world units "
                     "(default: half the median nearest-neighbour distance)")
    return parser


def _analytic(args: argparse.Namespace) -> synth.Volume:
    """sphere/torus volume from command-line options."""
    spacing = (args.spacing, 1.2 * args.spacing, 0.9 * args.spacing) if args.oblique else args.spacing
    rotation = synth.OBLIQUE_ROTATION if args.oblique else None
    if args.cmd == "sphere":
        return synth.sphere((args.size,) * 3, spacing, rotation)
    return synth.torus((args.size, args.size, max(args.size // 2, 5)), spacing, rotation)


def _camera_flags() -> str:
    """The recommended Fig. 2 inputs as executable flags."""
    flags = []
    for key, value in asdict(synth.MOBIUS_CAMERA).items():
        text = " ".join(f"{v:g}" for v in value) if isinstance(value, tuple) else f"{value:g}"
        flags.append(f"-{key} {text}")
    return " ".join(flags)


def _run(args: argparse.Namespace) -> None:
    encoding = "raw" if getattr(args, "raw", False) else "gzip"
    if args.cmd == "mobius":
        synth.write_nrrd(synth.mobius(), args.output, encoding)
    elif args.cmd in ("sphere", "torus"):
        synth.write_nrrd(_analytic(args), args.output, encoding)
    elif args.cmd == "png":
        png.nrrd_to_png(args.input, args.output, args.background, args.alpha)
    elif args.cmd == "seeds":
        points.write_seeds(args.volume, args.output, args.n, args.margin, args.seed, args.double, encoding)
    elif args.cmd == "points":
        notes = points.export_points(
            args.input, args.output, tuple(args.size), args.eye, args.at, args.up, args.fov, args.radius
        )
        for note in notes:
            print(f"{PROG}: note: {note}", file=sys.stderr)
    else:
        print(_camera_flags())


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        _run(args)
    except (OSError, ValueError, KeyError, EOFError, zlib.error, nrrd.NRRDError) as exc:
        return _fail(str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
    return 0


if __name__ == "__main__":
    sys.exit(main())
