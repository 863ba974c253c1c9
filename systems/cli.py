"""The ``rpo`` command: build FMUs, run systems, show FMU/system information.

argv is parsed only in :func:`main`; every rpo error ends as one line on
stderr and exit status 2, with the results written so far left on disk.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import sys
import time
from pathlib import Path

# Before numpy loads: scipy's bundled OpenBLAS slows small-matrix calls 5-100x on a
# 2-core machine once numba's threads are busy; these loops are all small matrices.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
# pykdtree's OpenMP queries (ICP): one thread did as well in the main job (3 alternating pairs of 300 s runs,
# wall -0.3 to -0.5 s) and does not oversubscribe a campaign's worker processes; numba's renderer keeps its
# own thread count (NUMBA_NUM_THREADS), measured the same 18.4 ms a pair either way
os.environ.setdefault("OMP_NUM_THREADS", "1")

from rpo.errors import RpoError  # noqa: E402

SYSTEMS = Path(__file__).resolve().parent
# the main job first: ``rpo run`` with no system runs the first one shipped
DEFAULT_SYSTEMS = ("proximity", "motion_estimation", "free_drift")


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    argv = sys.argv[1:] if argv is None else [str(a) for a in argv]
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help()
        return 1
    args.argv, args.quiet = ["rpo", *argv], getattr(args, "quiet", False)  # run.json records the line
    if args.quiet and hasattr(args, "no_progress"):
        args.no_progress = True
    from rpo.systems.master.interrupts import Terminated, orderly_stop

    # --quiet: the commands' output (paths, summaries) is dropped; errors still reach stderr
    silence = contextlib.redirect_stdout(io.StringIO()) if args.quiet else contextlib.nullcontext()
    try:
        with silence, orderly_stop():  # SIGTERM unwinds like Ctrl-C: temporary folders removed, rows whole
            return args.func(args) or 0
    except RpoError as exc:
        print(f"rpo: error: {exc}", file=sys.stderr)
        return 2
    except Terminated:
        print("rpo: terminated by SIGTERM (results so far are on disk)", file=sys.stderr)
        return 143  # 128 + SIGTERM, what a shell reports for a process killed by it
    except KeyboardInterrupt:
        print("rpo: interrupted (results so far are on disk)", file=sys.stderr)
        return 130


class _Parser(argparse.ArgumentParser):
    """argparse with the house's one-line error: a usage block may wrap over many lines."""

    def error(self, message: str):
        self.exit(2, f"rpo: error: {self.prog}: {message} (see {self.prog} --help)\n")


def _parser() -> argparse.ArgumentParser:
    from rpo import __version__

    parser = _Parser(prog="rpo", description="rpo-cosim: vision-based proximity operations co-simulation")
    parser.add_argument("--version", action="version", version=f"rpo-cosim {__version__}")
    parser.add_argument("-q", "--quiet", action="store_true", help=QUIET_HELP)
    sub = parser.add_subparsers(metavar="COMMAND")

    p = sub.add_parser("build", help="build the FMUs (build/fmus/ in a checkout, else the user cache)")
    p.add_argument("names", nargs="*", help="only FMUs whose script name contains one of these")
    p.add_argument("--out", type=Path, default=None,
                   help="output folder (default $RPO_FMU_DIR, build/fmus in a checkout, else the user cache)")
    p.add_argument("--no-kernels", action="store_true",
                   help="do not compile the numba kernels (by default done once, with a 10 s main-job run)")
    p.set_defaults(func=_cmd_build)

    p = sub.add_parser("run", help="run a system (.ssd or .ssp); default: the closed-loop manoeuvre")
    p.add_argument("system", nargs="?", type=Path,
                   help="system file or shipped name (default: %s)" % " or ".join(DEFAULT_SYSTEMS))
    p.add_argument("--fmu-dir", type=Path, default=None, help="where the project's FMUs are built and loaded from")
    p.add_argument("--stop-time", type=float, default=None, help="end time [s] (default: the system's)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default out/<system>)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="COMP.VAR=VALUE",
                   help="set a parameter; vectors as comma lists (dynamics.r_TC_H0=0,18,0)")
    p.add_argument("--output-interval", type=float, default=None, help="recording interval [s]")
    p.add_argument("--output-variables", nargs="+", default=None, metavar="PATTERN",
                   help="record only these comp.var names or fnmatch patterns ('dynamics.r_TC_H*' "
                        "'controller.*'; [ is literal); default every output")
    p.add_argument("--algorithm", choices=("gauss-seidel", "jacobi"), default=None,
                   help="order within a tick (default gauss-seidel)")
    p.add_argument("--drop", action="append", default=[], metavar="COMP=FRACTION",
                   help="drop that fraction of a component's outputs at random, e.g. camera=0.2")
    p.add_argument("--blackout", action="append", default=[], metavar="COMP=START:STOP",
                   help="drop a component's outputs from steps starting in [START, STOP) s, e.g. camera=300:330")
    p.add_argument("--seed", type=int, default=None, help="seed of --drop (default 0)")
    p.add_argument("--again", type=Path, default=None, metavar="RUN_JSON",
                   help="repeat the run an out/<x>/run.json records (into its folder, or --out)")
    p.add_argument("--no-progress", action="store_true", help="no progress (a bar on a terminal, else lines)")
    p.add_argument("--save-images", type=Path, default=None, metavar="DIR",
                   help="write every camera pair as PNG + index.csv + calibration.yaml (docs/images.md)")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("export", help="write a self-contained .ssp (FMUs inside) that libcosim also runs")
    p.add_argument("system", type=Path, help="system file or shipped name")
    p.add_argument("--out", type=Path, required=True, help="the .ssp archive to write")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="COMP.VAR=VALUE",
                   help="bake a parameter value into the archive")
    p.set_defaults(func=_cmd_export)

    p = sub.add_parser("info", help="variables of an FMU, or components and connections of a system")
    p.add_argument("path", type=Path)
    p.set_defaults(func=_cmd_info)

    p = sub.add_parser("animate", help="GIF of a finished run: the path in {T} beside the left camera image")
    p.add_argument("out_dir", type=Path, help="the run's output folder (with results.csv)")
    p.add_argument("--frames", type=int, default=60, help="most frames, spread over the run (default 60)")
    p.add_argument("--fps", type=float, default=6.0, help="frames per second (default 6)")
    p.add_argument("--out", type=Path, default=None, help="the GIF to write (default OUT_DIR/animation.gif)")
    p.add_argument("--system", default=None, help="system file or shipped name whose camera parameters to use")
    p.set_defaults(func=_cmd_animate)

    from rpo.systems.campaign.cli import add_parser as add_campaign

    add_campaign(sub)
    try:
        from rpo.renderer.cli_render import add_parser as add_render
    except ImportError:
        pass
    else:
        add_render(sub)
    for command in sub.choices.values():  # also after the command: rpo run --quiet
        command.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS, help=QUIET_HELP)
    return parser


QUIET_HELP = "no progress and no information lines (errors still one line on stderr)"


def _info(args, message: str) -> None:
    """An information line on stderr, unless --quiet."""
    if not getattr(args, "quiet", False):
        print(message, file=sys.stderr)


# -- build ---------------------------------------------------------------------
def _cmd_build(args) -> int:
    from rpo.systems.api import build_fmus

    built = build_fmus(args.out, args.names or None)
    for path in built:
        print(f"built {path}")
    if not args.names and not args.no_kernels:
        _warm_kernels(args.out)
    return 0


def _warm_kernels(fmu_dir: Path | None) -> None:
    """Fill the kernel cache with a 10 s main job when it is cold (issue 13.6): the first run is then fast."""
    from rpo.systems.api import load_system, run
    from rpo.systems.kernel_cache import cold_kernels, numba_cache_dir

    system = DEFAULT_SYSTEMS[0]
    fmus = [c.fmu for c in load_system(system, fmu_dir=fmu_dir, build=False).components]
    if not cold_kernels(fmus):
        print(f"kernels already compiled in {numba_cache_dir()}")
        return
    # no helpers here (rpo.systems.kernel_warmup): building the FMUs just now instantiated every block,
    # which compiled their kernels; the run compiles what is left and marks them warm
    print(f"compiling the numba kernels into {numba_cache_dir()} (a 10 s {system} run, once)...", flush=True)
    t0 = time.perf_counter()
    run(system, stop_time=10.0, report=False, fmu_dir=fmu_dir)  # marks them warm when it finishes
    print(f"kernels compiled in {time.perf_counter() - t0:.1f} s")


def ensure_fmus_built(structure, folder: Path | None = None) -> None:
    """Build the project's FMUs a system needs when missing or older than the code."""
    from rpo.fmus.build import ensure_built

    for path in ensure_built([c.fmu for c in structure.components], folder):
        print(f"rpo: built {path}", file=sys.stderr)


def _cmd_export(args) -> int:
    from rpo.systems.api import export, load_system

    structure = load_system(args.system)
    for item in args.sets:
        _apply_set(structure, item)
    print(f"rpo: exported {export(structure, args.out)}")
    return 0


# -- run -----------------------------------------------------------------------
def _compile_cold_kernels(args, fmus: list) -> None:
    """Say that numba compiles first, and do it on both cores (rpo.systems.kernel_warmup)."""
    from rpo.systems.kernel_warmup import warm_cold_kernels

    warm_cold_kernels(fmus, lambda line: _info(args, line))


def _cmd_run(args) -> int:
    from rpo.systems import provenance
    from rpo.fmus.build import build_all, stale_fmus
    from rpo.fmus.locations import fmu_dir
    from rpo.systems.api import _apply, _replay_and_images, load_system
    from rpo.systems.api import scenario_report as report_for
    from rpo.systems.master.options import RunOptions
    from rpo.systems.master.run import simulate_system
    from rpo.systems.kernel_cache import mark_warm
    from rpo.systems.outputs import claim

    request = _again(args) if args.again is not None else _request(args)
    structure = load_system(request.system_file, fmu_dir=request.fmu_dir, build=False)
    folder = fmu_dir(request.fmu_dir)
    stale = stale_fmus([c.fmu for c in structure.components], folder)
    if stale:  # a build instantiates every block, which compiles their numba kernels: silent otherwise
        _info(args, f"rpo: building the FMUs ({', '.join(f.name for f in stale)} missing or older than the code; "
                    f"a few seconds, 30-50 s with an empty kernel cache)")
        build_all(folder)  # what load_system(build=True) does when one is stale
    for item in request.set:
        _apply_set(structure, item)
    _apply(structure, request.set_values)  # a run.json written by rpo.run(set=...)
    out = args.out or (args.again.parent if args.again is not None else Path("out") / Path(request.system).stem)
    report = report_for(structure.name)
    if report is not None and request.output_variables is not None:  # the report reads columns left out
        _info(args, f"rpo: --output-variables: no {structure.name} summary or figures (they need every output)")
        report = None
    watchers = report.observers(structure) if report else []
    stop_time, savers = _replay_and_images(structure, request.stop_time, args.save_images)
    fmus = [c.fmu for c in structure.components]
    # The build instantiated every block, which compiled their kernels into the same cache (a fresh
    # install's first run: helpers then found every kernel compiled, 1.4-2.3 s for nothing)
    if not stale:
        _compile_cold_kernels(args, fmus)
    _info(args, f"rpo: running {request.system} -> {out}/")
    t0 = time.perf_counter()
    options = RunOptions(stop_time=stop_time, output_interval=request.output_interval,
                         record=request.output_variables, algorithm=request.algorithm, out_dir=out,
                         progress=not args.no_progress, observers=(*watchers, *savers),
                         manipulators=tuple(provenance.manipulators_of(request)))
    with claim(out):  # held over the run and its report: a second run into it is refused
        provenance.write_run_json(out, request, structure, args.argv)
        result = simulate_system(structure, options)
        mark_warm(fmus)
        _info(args, f"rpo: {result.sim_time:.1f} s simulated in {time.perf_counter() - t0:.2f} s "
                    f"({result.real_time_factor:.1f}x real time); results in {result.csv_path}")
        if report is not None:
            try:
                report.write(structure, result, out, watchers)
            except Exception as exc:  # noqa: BLE001 - a report bug must not hide the results on disk
                print(f"rpo: error: the {structure.name} report failed ({type(exc).__name__}: {exc}); "
                      f"the results are in {result.csv_path}", file=sys.stderr)
                return 1
            _info(args, f"rpo: summary and figures in {out}/")
    return 0


def _request(args):
    """The run the command line asks for, as run.json records it."""
    from rpo.systems.api import _system_path
    from rpo.systems.provenance import RunRequest, manipulators_of

    system = args.system or _default_system()
    seed = 0 if args.seed is None else args.seed
    drops, blackouts = _faults(args, seed)
    request = RunRequest(system=str(system), system_file=str(_system_path(system).resolve()), set=tuple(args.sets),
                         drops=drops, blackouts=blackouts, seed=seed, stop_time=args.stop_time,
                         output_interval=args.output_interval, algorithm=args.algorithm or "gauss-seidel",
                         output_variables=args.output_variables,
                         fmu_dir=str(args.fmu_dir.resolve()) if args.fmu_dir else None)
    manipulators_of(request)  # a fraction outside [0, 1] or an empty window: refused before loading
    return request


def _again(args):
    """The run a run.json records; options that would change it are refused."""
    from dataclasses import replace

    from rpo.systems.errors import SystemStructureError
    from rpo.systems.provenance import read_request

    given = [name for name, value in (("SYSTEM", args.system), ("--set", args.sets), ("--drop", args.drop),
                                      ("--blackout", args.blackout), ("--seed", args.seed),
                                      ("--stop-time", args.stop_time), ("--output-interval", args.output_interval),
                                      ("--algorithm", args.algorithm), ("--output-variables", args.output_variables))
             if value not in (None, [])]
    if given:
        raise SystemStructureError(f"--again repeats {args.again} as recorded; drop {', '.join(given)}",
                                   "command line")
    request = read_request(args.again)
    return replace(request, fmu_dir=str(args.fmu_dir.resolve())) if args.fmu_dir else request


def _default_system() -> Path:
    from rpo.systems.api import shipped_systems

    shipped = shipped_systems()
    return Path(next(n for n in DEFAULT_SYSTEMS if n in shipped))


def _faults(args, seed: int) -> tuple[list[dict], list[dict]]:
    """--drop and --blackout as run.json records them."""
    from rpo.systems.errors import SystemStructureError

    drops, blackouts = [], []
    try:
        for item in args.drop:
            comp, _, fraction = item.partition("=")
            drops.append({"component": comp, "fraction": float(fraction), "seed": seed})
        for item in args.blackout:
            comp, _, window = item.partition("=")
            start, _, stop = window.partition(":")
            blackouts.append({"component": comp, "start": float(start), "stop": float(stop)})
    except ValueError as exc:
        raise SystemStructureError(f"bad fault option: {exc}", "command line") from None
    return drops, blackouts


def _apply_set(structure, item: str) -> None:
    from rpo.systems.errors import SystemStructureError

    target, sep, raw = item.partition("=")
    if not sep or "." not in target:
        raise SystemStructureError(f"--set expects COMP.VAR=VALUE, got {item!r}", "command line")
    # parsed by the variable's declared type: "abc" for a Real or "maybe" for a Boolean is refused here
    structure.set_text(target.strip(), raw)


# -- animate -------------------------------------------------------------------
def _cmd_animate(args) -> int:
    from rpo.systems.reports.animate import AnimationOptions, animate, camera_params

    camera = {}
    if args.system is not None:
        from rpo.systems.api import _system_path

        camera = camera_params(_system_path(args.system))
    options = AnimationOptions(frames=args.frames, fps=args.fps, camera=camera)
    path = animate(args.out_dir, args.out, options)
    if not getattr(args, "quiet", False):
        print(path)
    return 0


# -- info ----------------------------------------------------------------------
def _cmd_info(args) -> int:
    from rpo.systems.errors import SystemStructureError

    path: Path = args.path
    if not path.is_file():
        raise SystemStructureError(f"file not found: {path}", "rpo info")
    if path.suffix.lower() == ".fmu":
        _print_fmu(path)
    elif path.suffix.lower() in (".ssd", ".ssp"):
        _print_system(path)
    else:
        raise SystemStructureError(f"expected an .fmu, .ssd or .ssp file, got {path.name}", "rpo info")
    return 0


def _print_fmu(path: Path) -> None:
    from rpo.systems.fmu_check import check_fmu

    md = check_fmu(path)  # a broken FMU: one line listing what is wrong with it
    print(f"{md.modelName}  (FMI {md.fmiVersion}, {md.generationTool})\n  {md.description or ''}\n")
    print(f"{'causality':<10} {'type':<8} {'name':<24} {'unit / description'}")
    for v in md.modelVariables:
        start = f" = {v.start}" if v.start is not None and v.type != "String" else ""
        print(f"{v.causality:<10} {v.type:<8} {v.name:<24} {v.description or ''}{start}")


def _print_system(path: Path) -> None:
    from rpo.systems.ssp import read_system

    s = read_system(path)
    print(f"system {s.name}: base step {s.base_step} s, {s.start_time} .. {s.stop_time} s")
    for c in s.components:
        print(f"  {c.name:<12} step {s.step_of(c):>6} s  {c.fmu}  ({len(c.params)} parameters set)")
    for con in s.connections:
        print(f"  {con}")


if __name__ == "__main__":
    raise SystemExit(main())
