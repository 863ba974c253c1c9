"""A campaign file (TOML) as frozen records, checked before anything runs.

:func:`load_campaign` reads and checks the file's own consistency (keys,
kinds, bounds, sizes written in the file); :func:`resolve` then checks it
against the system's FMUs (unknown component or variable, outputs, vector
sizes, metric columns) and fixes each dispersion's flat column names. Every
problem is one line naming the entry and the value (``docs/campaigns.md``).
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from rpo.systems.campaign.errors import CampaignError

__all__ = ["Campaign", "Dispersion", "Metric", "Criterion", "load_campaign", "parse_campaign", "resolve", "KINDS"]

# kind -> (required keys, optional keys)
KINDS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "uniform": (("low", "high"), ()),
    "normal": (("mean", "std"), ("low", "high")),
    "attitude": ((), ("nominal", "half_angle")),
    "direction": ((), ("axis", "half_angle", "scale")),
    "ball": (("center", "radius"), ()),
    "seed": ((), ()),
    "list": (("values",), ()),
    "grid": (("values",), ()),
    "choice": (("values",), ()),
}
REDUCTIONS = ("final", "max_abs", "rms", "mean", "min", "max")
_CAMPAIGN_KEYS = {"name", "system", "stop_time", "output_interval", "runs", "seed", "sampling", "timeout",
                  "report", "set"}
_METRIC_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_TRUNCATION_SIGMAS = 5.0  # a truncation window further than this from the mean is a typo, not a choice


@dataclass(frozen=True)
class Dispersion:
    """One dispersed parameter: ``target`` (``comp.var``), its kind and arguments.

    ``columns`` are the flat FMI names it sets (``comp.var[1]`` ...), filled
    by :func:`resolve`; ``fmi_type`` is ``Real``, ``Integer`` or ``Boolean``.
    """

    target: str
    kind: str
    args: dict[str, Any]
    columns: tuple[str, ...] = ()
    fmi_type: str = "Real"

    @property
    def size(self) -> int | None:
        """Size the file implies (None when the file does not say)."""
        a = self.args
        if self.kind == "attitude":
            return 4
        for key in ("center", "axis", "nominal"):
            if key in a:
                return len(a[key])
        if "values" in a and a["values"]:
            first = a["values"][0]
            return len(first) if isinstance(first, list) else 1
        if self.kind in ("uniform", "normal", "seed"):
            return 1
        return None


@dataclass(frozen=True)
class Metric:
    """A summary value (``summary``) or a reduction of a recorded ``column``."""

    name: str
    column: str | None = None
    reduce: str = "final"
    after: float | None = None
    summary: str | None = None
    item: int | None = None  # element of a list-valued summary entry ("median / p95 / max"), 0-based


@dataclass(frozen=True)
class Criterion:
    """``min <= metric <= max`` (either bound optional)."""

    metric: str
    min: float | None = None
    max: float | None = None


@dataclass(frozen=True)
class Campaign:
    """A checked campaign file."""

    name: str
    system: str
    runs: int
    seed: int
    stop_time: float | None = None
    output_interval: float | None = None
    sampling: str = "random"
    timeout: float = 3600.0
    report: bool = False
    set: dict[str, Any] = field(default_factory=dict)
    dispersions: tuple[Dispersion, ...] = ()
    metrics: tuple[Metric, ...] = ()
    criteria: tuple[Criterion, ...] = ()
    text: str = ""
    base_dir: str = "."

    @property
    def columns(self) -> list[str]:
        """Every dispersed flat column, in file order."""
        return [c for d in self.dispersions for c in d.columns]


def load_campaign(path: str | Path) -> Campaign:
    """Read and check a campaign file.

    Parameters
    ----------
    path : str or Path
        The TOML file; a relative ``system`` path is taken relative to it.

    Returns
    -------
    Campaign

    Raises
    ------
    CampaignError
        The file is missing, not TOML, or inconsistent (one line per problem).
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise CampaignError(f"{path}: cannot read the campaign file ({exc.strerror})") from None
    return parse_campaign(text, path.parent, path.stem)


def parse_campaign(text: str, base_dir: str | Path = ".", default_name: str = "campaign") -> Campaign:
    """Check a campaign given as TOML text (see :func:`load_campaign`)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CampaignError(f"campaign file is not valid TOML: {exc}") from None
    problems: list[str] = []
    unknown = sorted(set(data) - {"campaign", "dispersions", "metrics", "criteria"})
    problems += [f"unknown section [{k}]" for k in unknown]
    head = data.get("campaign", {})
    problems += [f"[campaign] unknown key {k!r}" for k in sorted(set(head) - _CAMPAIGN_KEYS)]
    if "system" not in head:
        problems.append("[campaign] needs system = a shipped name or an .ssd/.ssp file")
    dispersions = tuple(_dispersion(t, a, problems) for t, a in data.get("dispersions", {}).items())
    metrics = tuple(_metric(n, a, problems) for n, a in data.get("metrics", {}).items())
    names = {m.name for m in metrics}
    criteria = tuple(_criterion(n, a, names, problems) for n, a in data.get("criteria", {}).items())
    runs = _runs(head, dispersions, problems)
    seed = head.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        problems.append(f"[campaign] seed must be an integer >= 0, got {seed!r}")
    _check_head(head, problems)
    if problems:
        raise CampaignError("; ".join(problems))
    system = str(head["system"])
    if system.endswith((".ssd", ".ssp")) and not Path(system).is_absolute():
        system = str((Path(base_dir) / system).resolve())
    return Campaign(name=str(head.get("name", default_name)), system=system, runs=runs, seed=seed,
                    stop_time=head.get("stop_time"), output_interval=head.get("output_interval"),
                    sampling=head.get("sampling", "random"), timeout=float(head.get("timeout", 3600.0)),
                    report=bool(head.get("report", False)), set=dict(head.get("set", {})),
                    dispersions=dispersions, metrics=metrics, criteria=criteria, text=text,
                    base_dir=str(Path(base_dir).resolve()))


def _check_head(head: dict, problems: list[str]) -> None:
    for key in ("stop_time", "output_interval", "timeout"):
        v = head.get(key)
        if v is not None and not (_is_number(v) and v > 0):
            problems.append(f"[campaign] {key} must be a number > 0 s, got {v!r}")
    if head.get("sampling", "random") not in ("random", "lhs"):
        problems.append(f"[campaign] sampling must be 'random' or 'lhs', got {head['sampling']!r}")
    if not isinstance(head.get("set", {}), dict):
        problems.append("[campaign] set must be a table of 'comp.var' = value")


def _runs(head: dict, dispersions: tuple[Dispersion, ...], problems: list[str]) -> int:
    grid = math.prod(len(d.args.get("values") or [0]) for d in dispersions if d.kind == "grid")
    has_grid = any(d.kind == "grid" for d in dispersions)
    runs = head.get("runs", grid if has_grid else None)
    if runs is None:
        problems.append("[campaign] needs runs = N (number of runs)")
        return 0
    if not isinstance(runs, int) or isinstance(runs, bool) or runs < 1:
        problems.append(f"[campaign] runs must be an integer >= 1, got {runs!r}")
        return 0
    return runs


def _dispersion(target: str, args: Any, problems: list[str]) -> Dispersion:
    where = f"[dispersions.{target!r}]"
    if not isinstance(args, dict):
        problems.append(f"{where} must be a table with kind = ...")
        return Dispersion(target, "?", {})
    args = dict(args)
    kind = args.pop("kind", None)
    if "." not in target:
        problems.append(f"{where}: expected 'component.variable'")
    if kind not in KINDS:
        problems.append(f"{where} unknown kind {kind!r} (known: {', '.join(KINDS)})")
        return Dispersion(target, str(kind), args)
    required, optional = KINDS[kind]
    problems += [f"{where} ({kind}) needs {k!r}" for k in required if k not in args]
    problems += [f"{where} ({kind}) unknown key {k!r}" for k in sorted(set(args) - set(required) - set(optional))]
    if all(k in args for k in required):
        problems += [f"{where} ({kind}) {p}" for p in _bounds(kind, args)]
    return Dispersion(target, kind, args)


def _bounds(kind: str, a: dict) -> list[str]:
    """The impossible-bounds and wrong-size problems of one dispersion's arguments."""
    out = [f"{k} must be a number, got {a[k]!r}" for k in ("low", "high", "mean", "std", "radius",
                                                              "half_angle", "scale")
           if k in a and not _is_number(a[k])]
    out += [f"{k} must be a list of numbers, got {a[k]!r}" for k in ("center", "axis", "nominal")
            if k in a and not (isinstance(a[k], list) and a[k] and all(_is_number(x) for x in a[k]))]
    if out:
        return out
    lo, hi = a.get("low"), a.get("high")
    if lo is not None and hi is not None and not lo < hi:
        out.append(f"low = {lo} must be < high = {hi}")
    if kind == "normal":
        if a["std"] <= 0:
            out.append(f"std must be > 0, got {a['std']}")
        elif (lo is not None and lo > a["mean"] + _TRUNCATION_SIGMAS * a["std"]) or \
                (hi is not None and hi < a["mean"] - _TRUNCATION_SIGMAS * a["std"]):
            out.append(f"truncation [{lo}, {hi}] lies more than {_TRUNCATION_SIGMAS:g} std from the mean {a['mean']}")
    if "half_angle" in a and not 0 < a["half_angle"] <= math.pi:
        out.append(f"half_angle must be in (0, pi] rad, got {a['half_angle']}")
    if kind == "attitude" and "half_angle" in a and "nominal" not in a:
        out.append("half_angle needs a nominal quaternion")
    for key, size in (("nominal", 4), ("axis", 3)):
        if key in a and len(a[key]) != size:
            out.append(f"{key} must have {size} elements, got {len(a[key])}")
        elif key in a and math.hypot(*a[key]) < 1e-12:
            out.append(f"{key} must not be zero")
    if kind == "ball" and a["radius"] <= 0:
        out.append(f"radius must be > 0, got {a['radius']}")
    if "values" in a:
        out += _values_problems(a["values"])
    return out


def _values_problems(values: Any) -> list[str]:
    if not isinstance(values, list) or not values:
        return [f"values must be a non-empty list, got {values!r}"]
    sizes = {len(v) if isinstance(v, list) else 1 for v in values}
    return [] if len(sizes) == 1 else [f"values have different sizes {sorted(sizes)}"]


def _metric(name: str, args: Any, problems: list[str]) -> Metric:
    where = f"[metrics.{name}]"
    if not _METRIC_NAME.fullmatch(name):
        problems.append(f"{where}: a metric name must be an identifier, got {name!r}")
    if not isinstance(args, dict):
        problems.append(f"{where} must be a table")
        return Metric(name)
    extra = sorted(set(args) - {"column", "reduce", "after", "summary", "item"})
    problems += [f"{where} unknown key {k!r}" for k in extra]
    if ("column" in args) == ("summary" in args):
        problems.append(f"{where} needs exactly one of column = 'comp.var' or summary = 'key'")
    reduce = args.get("reduce", "final")
    if reduce not in REDUCTIONS:
        problems.append(f"{where} reduce must be one of {', '.join(REDUCTIONS)}, got {reduce!r}")
    after = args.get("after")
    if after is not None and not _is_number(after):
        problems.append(f"{where} after must be a time in s, got {after!r}")
    item = args.get("item")
    bad_item = not isinstance(item, int) or isinstance(item, bool) or item < 0 or "summary" not in args
    if item is not None and bad_item:
        problems.append(f"{where} item must be an integer >= 0 picking an element of a summary list, got {item!r}")
    return Metric(name, args.get("column"), reduce, after, args.get("summary"), item)


def _criterion(name: str, args: Any, metrics: set[str], problems: list[str]) -> Criterion:
    where = f"[criteria] {name}"
    if name not in metrics:
        problems.append(f"{where}: no metric named {name!r} (metrics: {', '.join(sorted(metrics)) or 'none'})")
    if not isinstance(args, dict) or not args or set(args) - {"min", "max"} or \
            not all(_is_number(v) for v in args.values()):
        problems.append(f"{where} must be {{ min = X, max = Y }} (either optional), got {args!r}")
        return Criterion(name)
    if "min" in args and "max" in args and args["min"] > args["max"]:
        problems.append(f"{where}: min = {args['min']} > max = {args['max']}")
    return Criterion(name, args.get("min"), args.get("max"))


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def resolve(campaign: Campaign, variables: dict[str, dict]) -> Campaign:
    """Check a campaign against the system's FMUs; fill the dispersions' columns.

    Parameters
    ----------
    campaign : Campaign
        As :func:`load_campaign` gives it.
    variables : dict
        Per component name, its FMI variables by name (``fmpy`` model
        variables: ``causality``, ``type``).

    Returns
    -------
    Campaign
        The same campaign with ``Dispersion.columns`` and ``fmi_type`` set.

    Raises
    ------
    CampaignError
        Unknown component or variable, a variable that cannot be set, a
        wrong vector size or type, a metric column that is not recorded.
    """
    problems: list[str] = []
    resolved = tuple(_resolve_one(d, variables, problems) for d in campaign.dispersions)
    for target in campaign.set:
        _columns(target, variables, problems, "[campaign.set]")
    for m in campaign.metrics:
        if m.column is not None:
            _columns(m.column, variables, problems, f"[metrics.{m.name}]", "recorded")
    seen: dict[str, str] = {}
    for d in resolved:
        for c in d.columns:
            if c in seen:
                problems.append(f"[dispersions.{d.target!r}] sets {c}, already set by {seen[c]!r}")
            seen[c] = d.target
    if problems:
        raise CampaignError("; ".join(problems))
    return replace(campaign, dispersions=resolved)


def _resolve_one(d: Dispersion, variables: dict[str, dict], problems: list[str]) -> Dispersion:
    where = f"[dispersions.{d.target!r}]"
    columns = _columns(d.target, variables, problems, where, "parameter")
    if not columns:
        return d
    comp, var = d.target.split(".", 1)
    fmi_type = variables[comp][columns[0].split(".", 1)[1]].type
    if d.size is not None and d.size != len(columns):
        problems.append(f"{where} ({d.kind}) gives {d.size} value(s), {d.target} has {len(columns)}")
    if d.kind == "seed" and fmi_type != "Integer":
        problems.append(f"{where} (seed) needs an Integer variable, {d.target} is {fmi_type}")
    elif d.kind not in ("seed", "list", "grid", "choice") and fmi_type != "Real":
        problems.append(f"{where} ({d.kind}) needs a Real variable, {d.target} is {fmi_type}")
    elif fmi_type == "String":
        problems.append(f"{where}: String variables cannot be dispersed ({d.target})")
    return replace(d, columns=tuple(columns), fmi_type=fmi_type)


def _columns(target: str, variables: dict[str, dict], problems: list[str], where: str,
             causality: str | None = None) -> list[str]:
    """Flat ``comp.var[k]`` names of ``target`` (a scalar or a vector base name), or [] with a problem."""
    comp, _, var = target.partition(".")
    if comp not in variables:
        problems.append(f"{where}: no component {comp!r} in the system (components: {', '.join(variables)})")
        return []
    names = variables[comp]
    found = [var] if var in names else []
    if not found:  # a vector base name: var[1], var[2] ... up to the first gap
        while f"{var}[{len(found) + 1}]" in names:
            found.append(f"{var}[{len(found) + 1}]")
    if not found:
        problems.append(f"{where}: {comp} has no variable {var!r}")
        return []
    kinds = {names[f].causality for f in found}
    if causality == "parameter" and not kinds <= {"parameter", "input"}:
        problems.append(f"{where}: {target} is an {kinds.pop()}, it cannot be set")
        return []
    if causality == "recorded" and any(names[f].type == "String" for f in found):
        problems.append(f"{where}: {target} is a String, it cannot be reduced")
        return []
    return [f"{comp}.{f}" for f in found]
