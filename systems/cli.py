"""The ``rpo`` command: build FMUs, run systems, show FMU/system information.

argv is parsed only in :func:`main`; every rpo error ends as one line on
stderr and exit status 2, with the results written so far left on disk.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

# Before numpy loads: scipy's bundled OpenBLAS slows small-matrix calls 5-100x on a
# 2-core machine once numba's threads are busy; these loops are all small matrices.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from rpo.errors import RpoError  # noqa: E402

SYSTEMS = Path(__file__).resolve().parent
# the main job first: ``rpo run`` with no system runs the first one shipped
DEFAULT_SYSTEMS = ("proximity", "motion_estimation", "free_drift")


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help()
        return 1
    from rpo.systems.master.interrupts import Terminated, orderly_stop

    try:
        with orderly_stop():  # SIGTERM unwinds like Ctrl-C: temporary folders removed, rows whole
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
    parser = _Parser(prog="rpo", description="rpo-cosim: vision-based proximity operations co-simulation")
    sub = parser.add_subparsers(metavar="COMMAND")

    p = sub.add_parser("build", help="build the FMUs (build/fmus/ in a checkout, else the user cache)")
    p.add_argument("names", nargs="*", help="only FMUs whose script name contains one of these")
    p.add_argument("--out", type=Path, default=None,
                   help="output folder (default $RPO_FMU_DIR, build/fmus in a checkout, else the user cache)")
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
    p.add_argument("--algorithm", choices=("gauss-seidel", "jacobi"), default="gauss-seidel")
    p.add_argument("--drop", action="append", default=[], metavar="COMP=FRACTION",
                   help="drop that fraction of a component's outputs at random, e.g. camera=0.2")
    p.add_argument("--blackout", action="append", default=[], metavar="COMP=START:STOP",
                   help="drop a component's outputs from steps starting in [START, STOP) s, e.g. camera=300:330")
    p.add_argument("--seed", type=int, default=0, help="seed of --drop")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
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

    from rpo.systems.campaign.cli import add_parser as add_campaign

    add_campaign(sub)
    try:
        from rpo.renderer.cli_render import add_parser as add_render
    except ImportError:
        pass
    else:
        add_render(sub)
    return parser


# -- build ---------------------------------------------------------------------
def _cmd_build(args) -> int:
    from rpo.systems.api import build_fmus

    for path in build_fmus(args.out, args.names or None):
        print(f"built {path}")
    return 0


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
def _cmd_run(args) -> int:
    from rpo.systems.master.options import RunOptions
    from rpo.systems.master.run import simulate_system
    from rpo.systems.api import scenario_report as report_for
    from rpo.systems.api import load_system
    from rpo.systems.outputs import claim

    path = args.system or _default_system()
    structure = load_system(path, fmu_dir=args.fmu_dir)  # builds missing or stale FMUs
    for item in args.sets:
        _apply_set(structure, item)
    out = args.out or (Path("out") / Path(path).stem)
    report = report_for(structure.name)
    watchers = report.observers(structure) if report else []
    print(f"rpo: running {path} -> {out}/", file=sys.stderr)
    t0 = time.perf_counter()
    options = RunOptions(stop_time=args.stop_time, output_interval=args.output_interval,
                         algorithm=args.algorithm, out_dir=out, progress=not args.no_progress,
                         observers=tuple(watchers), manipulators=tuple(_faults(args)))
    with claim(out):  # held over the run and its report: a second run into it is refused
        result = simulate_system(structure, options)
        print(f"rpo: {result.sim_time:.1f} s simulated in {time.perf_counter() - t0:.2f} s "
              f"({result.real_time_factor:.1f}x real time); results in {result.csv_path}")
        if report is not None:
            try:
                report.write(structure, result, out, watchers)
            except Exception as exc:  # noqa: BLE001 - a report bug must not hide the results on disk
                print(f"rpo: error: the {structure.name} report failed ({type(exc).__name__}: {exc}); "
                      f"the results are in {result.csv_path}", file=sys.stderr)
                return 1
            print(f"rpo: summary and figures in {out}/")
    return 0


def _default_system() -> Path:
    from rpo.systems.api import shipped_systems

    shipped = shipped_systems()
    return Path(next(n for n in DEFAULT_SYSTEMS if n in shipped))


def _faults(args) -> list:
    from rpo.systems.errors import SystemStructureError
    from rpo.systems.master.manipulators import Blackout, RandomDrops

    faults = []
    try:
        for item in args.drop:
            comp, _, fraction = item.partition("=")
            faults.append(RandomDrops(comp, float(fraction), seed=args.seed))
        for item in args.blackout:
            comp, _, window = item.partition("=")
            start, _, stop = window.partition(":")
            faults.append(Blackout(comp, float(start), float(stop)))
    except ValueError as exc:
        raise SystemStructureError(f"bad fault option: {exc}", "command line") from None
    return faults


def _apply_set(structure, item: str) -> None:
    from rpo.systems.errors import SystemStructureError

    target, sep, raw = item.partition("=")
    if not sep or "." not in target:
        raise SystemStructureError(f"--set expects COMP.VAR=VALUE, got {item!r}", "command line")
    # parsed by the variable's declared type: "abc" for a Real or "maybe" for a Boolean is refused here
    structure.set_text(target.strip(), raw)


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
