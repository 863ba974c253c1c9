"""``rpo render``: write the stereo pair and the depth of one pose as PNG files.

Files written to ``--out``: ``left.png``, ``right.png`` (8-bit grey) and
``depth.png`` (16-bit, left-camera depth in millimetres, 0 = background).

Example::

    rpo render --r-CT-C 0 -18 0 --q-TC 0 0 0 1 --sun-C 0.3 1 0.5 --out out/
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

from rpo.blocks.errors import RpoError


def _configure(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    p.add_argument("--r-CT-C", dest="r_CT_C", nargs=3, type=float, default=[0.0, -18.0, 0.0],
                   metavar=("X", "Y", "Z"), help="chaser->target position in {C} [m] (default 0 -18 0)")
    p.add_argument("--q-TC", dest="q_TC", nargs=4, type=float, default=[0.0, 0.0, 0.0, 1.0],
                   metavar=("X", "Y", "Z", "W"), help="attitude of {T} relative to {C}, scalar-last")
    p.add_argument("--sun-C", dest="sun_C", nargs=3, type=float, default=[0.0, 1.0, 0.0],
                   metavar=("X", "Y", "Z"), help="direction toward the Sun in {C}")
    p.add_argument("--results", type=Path, default=None,
                   help="take the pose from a run's results.csv (dynamics.r_CT_C, q_TC, sun_C) at --time")
    p.add_argument("--time", type=float, default=None, help="scenario time [s] to read from --results")
    p.add_argument("--out", type=Path, default=Path("."), help="output folder (created)")
    p.add_argument("--target", default="", help="mesh file of the target in {T} ('' = default satellite)")
    p.add_argument("--scale", type=float, default=1.0, help="mesh units -> m")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--hfov-deg", type=float, default=35.0)
    p.add_argument("--baseline", type=float, default=0.4, help="[m]")
    p.add_argument("--exposure", type=float, default=0.9)
    p.add_argument("--noise", type=float, default=1.0, help="read noise [DN]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--frame", type=int, default=0, help="frame index (noise stream)")
    p.add_argument("--backend", choices=("raster", "rays"), default="raster")
    p.set_defaults(func=run)
    return p


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``render`` sub-command to an ``argparse`` sub-parser set."""
    return _configure(subparsers.add_parser("render", help="render a stereo pair + depth PNG for one pose",
                                            description=__doc__.split("\n\n")[0]))


def run(args: argparse.Namespace) -> int:
    """Render and write the files; returns the exit code (prints the paths)."""
    from rpo.blocks.scene.rig import StereoRig
    from rpo.blocks.scene.target import target_from_spec
    from rpo.renderer.lighting import Sensor
    from rpo.renderer.render import Renderer

    if args.time is not None and args.results is None:  # it would quietly render the default pose
        raise RpoError(f"rpo render: --time {args.time:g} needs --results CSV (the run to take the pose from)")
    if args.results is not None:
        args.r_CT_C, args.q_TC, args.sun_C = pose_from_results(args.results, args.time)
    rig = StereoRig(args.width, args.height, args.hfov_deg, args.baseline)
    r = Renderer(target_from_spec(args.target, args.scale), rig,
                 Sensor(exposure=args.exposure, read_noise=args.noise, seed=args.seed), backend=args.backend)
    f = r.render(np.array(args.r_CT_C), np.array(args.q_TC), np.array(args.sun_C), frame=args.frame)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    depth_mm = np.where(f.mask, np.clip(np.round(f.depth * 1000.0), 1, 65535), 0).astype(np.uint16)
    for name, img in (("left.png", f.left), ("right.png", f.right), ("depth.png", depth_mm)):
        if not cv2.imwrite(str(out / name), img):
            raise RpoError(f"rpo render: could not write {out / name}")
        print(out / name)
    if not f.in_fov:
        print("note: the target is not in the field of view of both cameras", file=sys.stderr)
    return 0


def pose_from_results(path: Path, t: float | None) -> tuple[list, list, list]:
    """``r_CT_C``, ``q_TC``, ``sun_C`` of the dynamics at the sample nearest ``t`` of a results CSV."""
    from fmpy.util import read_csv

    if t is None:
        raise RpoError("rpo render: --results needs --time")
    if not Path(path).is_file():
        raise RpoError(f"rpo render: results file not found: {path}")
    data = read_csv(str(path))
    columns = {"r_CT_C": 3, "q_TC": 4, "sun_C": 3}
    missing = [f"dynamics.{n}[1]" for n in columns if f"dynamics.{n}[1]" not in data.dtype.names]
    if missing:
        raise RpoError(f"rpo render: {path} has no columns {missing} (record the dynamics' outputs)")
    times = data["time"]
    if not times[0] - 1e-9 <= t <= times[-1] + 1e-9:
        raise RpoError(f"rpo render: --time {t} s outside the run ({times[0]:g} .. {times[-1]:g} s)")
    row = data[int(np.argmin(np.abs(times - t)))]
    return tuple([float(row[f"dynamics.{n}[{i}]"]) for i in range(1, size + 1)] for n, size in columns.items())


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry point: ``python -m rpo.renderer.cli_render ...``."""
    args = _configure(argparse.ArgumentParser(prog="rpo render", description=__doc__.split("\n\n")[0])).parse_args(argv)
    try:
        return run(args)
    except RpoError as exc:
        print(f"rpo render: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
