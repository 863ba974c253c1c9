"""Dispersions: pure draws from a numpy ``Generator``, and the campaign's design.

Every draw function takes the generator first and returns plain floats or
a float array; :func:`design` gives each run's flat values. Run ``i`` draws
dispersion ``name`` from its own stream ``SeedSequence([seed, i, crc32(name)])``,
so the values depend only on the file and the seed (not on the worker count
or the order runs finish in), and adding a dispersion leaves the others'
values unchanged.
"""

from __future__ import annotations

import itertools
import math
import zlib
from typing import Any, Sequence

import numpy as np
from scipy import optimize, special
from scipy.spatial.transform import Rotation

from rpo.systems.campaign.spec import Campaign, Dispersion

__all__ = ["uniform", "normal", "attitude", "attitude_in_cone", "direction", "in_ball", "noise_seed",
           "design", "run_seed", "stream"]

SEED_HIGH = 2**31 - 1  # FMI Integer is 32-bit signed: seeds in [0, 2**31 - 1)
_LHS_KINDS = ("uniform", "normal")


def uniform(rng: np.random.Generator, low: float, high: float) -> float:
    """One value uniform in ``[low, high)``."""
    return float(rng.uniform(low, high))


def normal(rng: np.random.Generator, mean: float, std: float, low: float | None = None,
           high: float | None = None) -> float:
    """One normal value, optionally truncated to ``[low, high]``."""
    return normal_from_unit(float(rng.random()), mean, std, low, high)


def normal_from_unit(u: float, mean: float, std: float, low: float | None = None,
                     high: float | None = None) -> float:
    """The (truncated) normal quantile at ``u`` in [0, 1) (inverse CDF: LHS uses it too).

    Truncation is the distribution conditioned on ``[low, high]``, never a clip.
    """
    # Phi and its inverse as ufuncs (scipy.stats.truncnorm.ppf costs ~1 ms a call);
    # accurate within the 5-sigma truncation windows spec.py allows; the clip is for round-off only
    pa = 0.0 if low is None else float(special.ndtr((low - mean) / std))
    pb = 1.0 if high is None else float(special.ndtr((high - mean) / std))
    return float(np.clip(mean + std * special.ndtri(pa + u * (pb - pa)),
                         -np.inf if low is None else low, np.inf if high is None else high))


def attitude(rng: np.random.Generator) -> np.ndarray:
    """A quaternion (scalar-last) uniform on SO(3) (Haar measure)."""
    return Rotation.random(random_state=rng).as_quat()


def attitude_in_cone(rng: np.random.Generator, nominal: Sequence[float], half_angle: float) -> np.ndarray:
    """A quaternion uniform on SO(3) restricted to within ``half_angle`` [rad] of ``nominal``.

    The rotation angle from the nominal has the Haar density restricted to
    ``[0, half_angle]``, ``p(theta) ~ 1 - cos(theta)`` (CDF ``theta - sin(theta)``);
    its axis is uniform on the sphere. The offset is applied in the body frame.
    """
    u = float(rng.random()) * (half_angle - math.sin(half_angle))
    # theta - sin(theta) is increasing on [0, pi]: one root in [0, half_angle]
    theta = 0.0 if u == 0.0 else optimize.brentq(lambda t: t - math.sin(t) - u, 0.0, half_angle, xtol=1e-15)
    axis = direction(rng)
    q0 = np.asarray(nominal, dtype=float)
    q0 = q0 / np.linalg.norm(q0)
    # Hamilton product q0 (x) dq, scalar-last (scipy's Rotation composition), in numpy: a
    # Rotation object per draw costs more than the whole draw
    dv, dw = axis * math.sin(theta / 2), math.cos(theta / 2)
    v0, w0 = q0[:3], q0[3]
    return np.append(w0 * dv + dw * v0 + np.cross(v0, dv), w0 * dw - v0 @ dv)


def direction(rng: np.random.Generator, axis: Sequence[float] | None = None,
              half_angle: float | None = None) -> np.ndarray:
    """A unit 3-vector uniform on the sphere, or on the cap of ``half_angle`` [rad] about ``axis``."""
    if axis is None or half_angle is None:
        v = rng.standard_normal(3)
        return v / np.linalg.norm(v)
    # uniform on a cap: cos(angle from the axis) is uniform in [cos(half_angle), 1]
    cos_t = 1.0 - float(rng.random()) * (1.0 - math.cos(half_angle))
    phi = 2.0 * math.pi * float(rng.random())
    sin_t = math.sqrt(max(0.0, 1.0 - cos_t * cos_t))
    z = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    # an orthonormal basis (u, w, z) about the axis: u from the coordinate axis least along z
    u = np.cross(z, np.eye(3)[int(np.argmin(np.abs(z)))])
    u /= np.linalg.norm(u)
    w = np.cross(z, u)
    return sin_t * math.cos(phi) * u + sin_t * math.sin(phi) * w + cos_t * z


def in_ball(rng: np.random.Generator, center: Sequence[float], radius: float) -> np.ndarray:
    """A point uniform in the ball of ``radius`` about ``center`` (any dimension)."""
    c = np.asarray(center, dtype=float)
    v = rng.standard_normal(c.size)
    # radius ~ R * U^(1/d): the volume inside r grows as r^d
    return c + v / np.linalg.norm(v) * radius * float(rng.random()) ** (1.0 / c.size)


def noise_seed(rng: np.random.Generator) -> int:
    """An integer noise seed in ``[0, 2**31 - 1)``."""
    return int(rng.integers(0, SEED_HIGH))


def stream(seed: int, index: int, target: str) -> np.random.Generator:
    """The generator of dispersion ``target`` in run ``index``."""
    return np.random.default_rng(np.random.SeedSequence([seed, index, zlib.crc32(target.encode())]))


def run_seed(seed: int, index: int) -> int:
    """The ``seed`` column of run ``index``: ``SeedSequence([seed, index])``'s first word."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


def _draw(d: Dispersion, rng: np.random.Generator, index: int, grid_value: Any) -> Any:
    a = d.args
    if d.kind == "uniform":
        return uniform(rng, a["low"], a["high"])
    if d.kind == "normal":
        return normal(rng, a["mean"], a["std"], a.get("low"), a.get("high"))
    if d.kind == "attitude":
        return attitude_in_cone(rng, a["nominal"], a["half_angle"]) if "half_angle" in a else attitude(rng)
    if d.kind == "direction":
        return direction(rng, a.get("axis"), a.get("half_angle")) * float(a.get("scale", 1.0))
    if d.kind == "ball":
        return in_ball(rng, a["center"], a["radius"])
    if d.kind == "seed":
        return noise_seed(rng)
    if d.kind == "list":
        return a["values"][index % len(a["values"])]
    if d.kind == "choice":
        return a["values"][int(rng.integers(len(a["values"])))]
    return grid_value  # grid


def design(campaign: Campaign) -> list[dict[str, Any]]:
    """Every run's dispersed values, flat: ``[{column: value}, ...]`` for runs 0 .. N-1.

    Parameters
    ----------
    campaign : Campaign
        Resolved (:func:`~rpo.systems.campaign.spec.resolve`): each dispersion
        knows its columns and FMI type.

    Returns
    -------
    list of dict
        Python scalars: float (Real), int (Integer), bool (Boolean).
    """
    grids = [d for d in campaign.dispersions if d.kind == "grid"]
    combos = list(itertools.product(*(d.args["values"] for d in grids))) or [()]
    lhs = _lhs(campaign) if campaign.sampling == "lhs" else {}
    rows = []
    for i in range(campaign.runs):
        grid_values = dict(zip((d.target for d in grids), combos[i % len(combos)]))
        row: dict[str, Any] = {}
        for d in campaign.dispersions:
            if d.target in lhs:
                value = lhs[d.target][i]
            else:
                value = _draw(d, stream(campaign.seed, i, d.target), i, grid_values.get(d.target))
            row.update(zip(d.columns, _typed(np.atleast_1d(value).tolist(), d.fmi_type)))
        rows.append(row)
    return rows


def _lhs(campaign: Campaign) -> dict[str, list[float]]:
    """Latin hypercube values of the uniform and normal dispersions, per target."""
    from scipy.stats import qmc

    dims = [d for d in campaign.dispersions if d.kind in _LHS_KINDS]
    if not dims:
        return {}
    rng = np.random.default_rng(np.random.SeedSequence([campaign.seed]))
    u = qmc.LatinHypercube(d=len(dims), seed=rng).random(campaign.runs)
    out = {}
    for j, d in enumerate(dims):
        a = d.args
        if d.kind == "uniform":
            out[d.target] = [a["low"] + x * (a["high"] - a["low"]) for x in u[:, j].tolist()]
        else:
            out[d.target] = [normal_from_unit(x, a["mean"], a["std"], a.get("low"), a.get("high"))
                             for x in u[:, j].tolist()]
    return out


def _typed(values: list[Any], fmi_type: str) -> list[Any]:
    if fmi_type == "Integer":
        return [int(v) for v in values]
    if fmi_type == "Boolean":
        return [bool(v) for v in values]
    return [float(v) for v in values]
