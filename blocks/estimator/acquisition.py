"""Global pose acquisition: the target's pose with no trusted prior.

Tracking (:mod:`rpo.blocks.estimator.measurement`) pre-aligns ICP at the
filters' prediction and refuses a fit that moves more than its divergence
guard from it, so a prior wrong by tens of degrees never gives a measurement.
Acquisition searches instead:

1. **Attitude hypotheses** covering SO(3): the 60 rotations of the icosahedral
   group (``Rotation.create_group("I")``, neighbours 36-72 deg apart) applied
   to the prior, plus the prior itself, so a good prior is one of them.
2. **Position** for each attitude from the stereo points: the measured point
   centroid minus the centroid of the front surface visible at that attitude,
   so a position prior wrong by metres does not matter.
3. **Coarse ICP** (few iterations, few points, no divergence guard) from
   every hypothesis, scored by the truncated mean squared distance of *all*
   measured points to the front surface at the fitted pose: a pose that
   explains only part of the points scores badly.
4. The best ``n_refine`` distinct poses are **refined** by the tracking
   ICP (two passes, front surface refreshed) and scored again.
5. **Symmetry competitors**: a box-like bus seen at close range, with the
   paddle and antenna out of view, looks the same turned by 90 or 180 deg
   about a body axis. Such a twin need not be among the refined poses (the
   coarse stage keeps only the best few), and then nothing competes with a
   wrong pose. So the best refined pose is turned by the 23 rotations of a
   box (the octahedral group about the {T} axes), each turn gets the coarse
   ICP, and the best ``n_twins`` distinct ones are refined and scored too.
6. **Ambiguity rule**: the best pose is returned only if the best *distinct*
   competitor (more than ``distinct_deg`` away) scores at least
   ``ambiguity_ratio`` times worse; otherwise the view is reported ambiguous
   (a near-symmetric view), never as a confident pose.
7. **Reach** (``within_deg``, the rate check only): an image acquired a few
   seconds after an acquisition cannot show the target turned further than
   its largest rate allows, so poses beyond that reach of the prediction
   neither compete nor win. At close range the bus's 180 deg twins are
   otherwise as good as the truth, and a fast tumble needs the rate check.

The caller then measures the image once more from the acquired pose with the
tracking pipeline (ROI, front surface, reliability checks), so an acquired
measurement is classified exactly as a tracked one.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from rpo.blocks.errors import ParameterError
from rpo.blocks.estimator.front_surface import FrontSurfaceModel
from rpo.blocks.estimator.icp import IcpConfig, icp
from rpo.blocks.estimator.nearest import NearestPoints
from rpo.blocks.estimator.registration import register
from rpo.blocks.frames import angle_between, canonical, dcm

__all__ = ["Acquisition", "AcquisitionConfig", "AcquisitionResult", "hypotheses"]

_GROUP = Rotation.create_group("I")  # 60 rotations, built once
_BOX = [g for g in Rotation.create_group("O") if g.magnitude() > 1e-9]  # a box's 23 turns in {T}


@dataclass(frozen=True)
class AcquisitionConfig:
    """Parameters of :func:`acquire`.

    Parameters
    ----------
    n_points : int
        Measured points used by the coarse ICP (a random subset).
    n_model_points : int
        Front-surface points per coarse hypothesis.
    coarse_iterations : int
        ICP iterations per hypothesis before the pruning.
    n_refine : int
        Distinct hypotheses refined by the full ICP.
    truncation : float
        Distance at which a point's squared error stops growing [m].
    ambiguity_ratio : float
        Smallest ratio of the second-best distinct score to the best for an
        unambiguous acquisition (> 1).
    distinct_deg : float
        Poses closer than this in attitude are the same hypothesis [deg].
    coarse_samples : int
        Model surface samples of the coarse stage's sparse model.
    n_twins : int
        Symmetry competitors of the best pose refined (0: none).
    slides : int
        Translation-only steps per hypothesis before its coarse ICP, taken
        when the target can overflow the field of view (close range).
    """

    n_points: int = 300
    n_model_points: int = 300
    coarse_iterations: int = 6
    n_refine: int = 4
    truncation: float = 0.3
    ambiguity_ratio: float = 1.5
    distinct_deg: float = 20.0
    coarse_samples: int = 5000
    n_twins: int = 2
    slides: int = 5  # 40 rendered 6-10 m views: 21 -> 26 right (20 steps: 24, and 1.5x the time)

    def __post_init__(self) -> None:
        problems = [f"{k}={getattr(self, k)} (>= 1)" for k in ("n_points", "n_model_points", "coarse_iterations",
                                                                  "n_refine", "coarse_samples") if getattr(self, k) < 1]
        if not self.ambiguity_ratio >= 1.0:
            problems.append(f"ambiguity_ratio={self.ambiguity_ratio} (>= 1)")
        if not self.truncation > 0.0:
            problems.append(f"truncation={self.truncation} (> 0 m)")
        if problems:
            raise ParameterError("AcquisitionConfig: " + "; ".join(problems))


@dataclass(frozen=True)
class AcquisitionResult:
    """Outcome of :func:`acquire`.

    Attributes
    ----------
    ok : bool
        An unambiguous pose was found.
    reason : str
        ``"ok"``, ``"ambiguous: ..."`` or why nothing was found.
    q_TC : (4,) ndarray
        Best quaternion {C}->{T}, scalar-last (the prior when none).
    r_CT_C : (3,) ndarray
        Best chaser->target position in {C} [m] (the prior when none).
    score : float
        Truncated RMS distance of the measured points at the best pose [m].
    ratio : float
        Second-best distinct score / best score (inf when there is none).
    hypotheses : int
        Attitude hypotheses tried.
    """

    ok: bool
    reason: str
    q_TC: np.ndarray
    r_CT_C: np.ndarray
    score: float = float("nan")
    ratio: float = float("inf")
    hypotheses: int = 0


def hypotheses(q_prior: np.ndarray) -> np.ndarray:
    """Attitude hypotheses q_TC covering SO(3), the prior first.

    Parameters
    ----------
    q_prior : (4,) ndarray
        Prior quaternion {C}->{T}, scalar-last.

    Returns
    -------
    (61, 4) ndarray
        The prior, then the icosahedral group applied to it (the identity
        element again last is dropped).
    """
    prior = Rotation.from_quat(q_prior)
    group = [g for g in _GROUP if g.magnitude() > 1e-9]
    return np.array([prior.as_quat()] + [(g * prior).as_quat() for g in group])


def _score(front: Any, P: np.ndarray, q_TC: np.ndarray, r_CT_C: np.ndarray, cap: float) -> float:
    """Truncated RMS point-to-plane distance of the points P (in {C}) to a front surface [m].

    A point farther than ``cap`` from every model point counts ``cap``; the
    distance along the nearest model normal removes the sampling spacing of
    the model points, so the correct pose scores near the stereo noise.
    """
    x = (P - r_CT_C) @ dcm(q_TC).T  # measured points in {T}
    d, idx = NearestPoints(front.points_T).query(x, cap)
    e = np.full(len(x), cap)
    hit = np.isfinite(d)
    e[hit] = np.abs(np.einsum("ij,ij->i", x[hit] - front.points_T[idx[hit]], front.normals_T[idx[hit]]))
    return float(np.sqrt(np.mean(np.minimum(e, cap) ** 2)))


def _centred(front: FrontSurfaceModel, rig: Any, q: np.ndarray, r: np.ndarray, P: np.ndarray,
             n: int, seed: int) -> tuple[np.ndarray, Any]:
    """Position putting the visible model's centroid on the points' centroid, and that front."""
    fs = front.visible(q, r, rig, n, seed=seed, both_cameras=False)
    if fs.n_points == 0:
        return r, fs
    return P.mean(axis=0) - dcm(q).T @ fs.points_T.mean(axis=0), fs


def _slide(P: np.ndarray, fs: Any, q: np.ndarray, r: np.ndarray, steps: int) -> np.ndarray:
    """Position after translation-only ICP steps at a fixed attitude [m].

    The centroid match assumes the points cover the whole visible model; at
    close range they cover only what is lit and matchable (no shadowed
    faces, no left-edge columns the right camera cannot see), and the two
    centroids can be a metre apart. Each step moves the model by the mean
    offset of every measured point from its nearest model point, which
    needs no such coverage; the attitude stays the hypothesis', so the
    coarse ICP starts with the translation no longer pulling it.
    """
    if steps <= 0:
        return r
    D_TC = dcm(q)
    tree = NearestPoints(fs.points_T)
    for _ in range(steps):
        x = (P - r) @ D_TC.T  # measured points in {T}
        _, idx = tree.query(x)
        r = r + np.mean(x - fs.points_T[idx], axis=0) @ D_TC  # the mean offset, back in {C}
    return r


def _coarse(P: np.ndarray, front: FrontSurfaceModel, rig: Any, qs: np.ndarray, cfg: AcquisitionConfig,
            icp_cfg: IcpConfig, seed: int) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """(score, q, r) of a short ICP from every hypothesis, best first."""
    # the range only sets which side of the target is seen: start 2 m behind the points
    r0 = P.mean(axis=0) + 2.0 * np.asarray(rig.D_KC, float)[2]
    out = []
    for q in qs:
        r, fs = _centred(front, rig, q, r0, P, cfg.n_model_points, seed)
        if fs.n_points < icp_cfg.min_points:
            continue
        r = _slide(P, fs, q, r, cfg.slides)
        res = icp(P, fs.points_T, fs.normals_T, q, r, icp_cfg)
        if not res.ok:
            continue
        fs2 = front.visible(res.q_TC, res.r_CT_C, rig, cfg.n_model_points, seed=seed, both_cameras=False)
        if fs2.n_points < icp_cfg.min_points:
            continue
        out.append((_score(fs2, P, res.q_TC, res.r_CT_C, cfg.truncation), res.q_TC, res.r_CT_C))
    out.sort(key=lambda h: h[0])
    return out


def _distinct(ranked: list, k: int, deg: float) -> list:
    """The first ``k`` entries of a ranked (score, q, r) list that differ by > ``deg`` in attitude."""
    kept: list = []
    for h in ranked:
        if all(np.degrees((Rotation.from_quat(h[1]).inv() * Rotation.from_quat(o[1])).magnitude()) > deg
               for o in kept):
            kept.append(h)
        if len(kept) == k:
            break
    return kept


def _within(q_ref: np.ndarray, deg: float | None):
    """Filter of ranked (score, q, r) lists: the entries within ``deg`` of ``q_ref`` (all if None)."""
    if deg is None or deg >= 180.0:
        return lambda ranked: ranked
    limit = np.radians(deg)
    return lambda ranked: [h for h in ranked if angle_between(q_ref, h[1]) <= limit]


class Acquisition:
    """Global pose search over SO(3), prepared once per block (module docstring).

    Parameters
    ----------
    model : TargetModel or trimesh.Trimesh
        The target in {T} [m].
    rig : StereoRig
        Camera geometry.
    icp_config : IcpConfig
        The tracking ICP's configuration (the refinement; its guards apply
        to each hypothesis' own start).
    fine : FrontSurfaceModel
        The tracking pipeline's dense model (refinement and final scores).
    config : AcquisitionConfig
        Search parameters.
    seed : int
        Seed of the coarse model sampling and the point subsets.
    """

    def __init__(self, model: Any, rig: Any, icp_config: IcpConfig, fine: FrontSurfaceModel,
                 config: AcquisitionConfig = AcquisitionConfig(), seed: int = 0) -> None:
        # a sparse model for the ~60 coarse fits: its visibility tests cost a sixth of the dense one's
        self.coarse = FrontSurfaceModel(model, config.coarse_samples, seed=seed)
        self.fine, self.rig, self.icp_config, self.config, self.seed = fine, rig, icp_config, config, int(seed)

    def acquire(self, points_C: np.ndarray, q_prior: np.ndarray, r_prior: np.ndarray,
                within_deg: float | None = None) -> AcquisitionResult:
        """Pose of the target from stereo points alone.

        Parameters
        ----------
        points_C : (n, 3) ndarray
            Measured stereo points in {C} [m] (from the whole image).
        q_prior, r_prior : (4,) and (3,) ndarray
            Prior quaternion {C}->{T} and position in {C} [m]: one hypothesis,
            and what is returned when nothing is found.
        within_deg : float, optional
            Only poses within this angle of ``q_prior`` compete [deg]: the
            reach of a target whose rate is bounded, since an attitude fixed
            moments before (the rate check after an acquisition). A symmetry
            twin turned 180 deg away is then no competitor, and no answer
            either. None: the whole of SO(3).

        Returns
        -------
        AcquisitionResult
            Never raises for unusable points (``ok=False`` and the reason).
        """
        cfg, icp_cfg = self.config, self.icp_config
        P_all = np.asarray(points_C, float).reshape(-1, 3)
        P_all = P_all[np.isfinite(P_all).all(axis=1)]
        q0, r0 = canonical(q_prior), np.asarray(r_prior, float)
        if len(P_all) < max(icp_cfg.min_points, 3):
            return AcquisitionResult(False, f"too few stereo points to acquire: {len(P_all)}", q0, r0)
        rng = np.random.default_rng(self.seed)
        P = P_all[rng.choice(len(P_all), cfg.n_points, replace=False)] if len(P_all) > cfg.n_points else P_all
        coarse_cfg = replace(icp_cfg, max_iterations=cfg.coarse_iterations, max_rotation_deg=180.0,
                             max_translation=1e3, tolerance=1e-3)
        qs = hypotheses(q0)
        # the score's truncation follows the stereo depth noise (grows as range^2) beyond 20 m
        distance = float(np.linalg.norm(P_all.mean(axis=0)))  # [m] to the measured surface
        rho = max(distance / 20.0, 1.0)
        cfg = replace(cfg, truncation=cfg.truncation * rho**2)
        if distance * 0.5 * self.rig.width / self.rig.fx > self.coarse.radius:
            # the whole target fits in the view: the centroid match holds, no slides (the
            # acquisitions beyond ~14 m stay those of before)
            cfg = replace(cfg, slides=0)
        reach = _within(q0, within_deg)
        ranked = reach(_coarse(P, self.coarse, self.rig, qs, cfg, coarse_cfg, self.seed))
        refined = []
        for _, q, r in _distinct(ranked, cfg.n_refine, cfg.distinct_deg):
            res, fs = register(P_all, self.fine, self.rig, q, r, icp_cfg, 1000, passes=2)
            if res.ok:
                refined.append((_score(fs, P_all, res.q_TC, res.r_CT_C, cfg.truncation), res.q_TC, res.r_CT_C))
        refined.sort(key=lambda h: h[0])
        if refined and cfg.n_twins:
            refined = self._with_twins(refined, P, P_all, cfg, coarse_cfg)
        best = _distinct(reach(refined), 2, cfg.distinct_deg)
        if not best:
            return AcquisitionResult(False, "no attitude hypothesis fitted the stereo points", q0, r0,
                                     hypotheses=len(qs))
        score, q, r = best[0]
        ratio = best[1][0] / max(score, 1e-9) if len(best) > 1 else float("inf")
        if ratio < cfg.ambiguity_ratio:
            return AcquisitionResult(False, f"ambiguous: the second-best distinct pose scores {ratio:.2f} x the "
                                     f"best (< {cfg.ambiguity_ratio})", canonical(q), r, score, ratio, len(qs))
        return AcquisitionResult(True, "ok", canonical(q), np.asarray(r, float), score, ratio, len(qs))

    def _with_twins(self, refined: list, P: np.ndarray, P_all: np.ndarray, cfg: AcquisitionConfig,
                    coarse_cfg: IcpConfig) -> list:
        """The refined list with the best pose's symmetry competitors added, best first."""
        best = Rotation.from_quat(refined[0][1])
        twins = np.array([(g * best).as_quat() for g in _BOX])  # D_TC' = G D_TC: the model turned in {T}
        ranked = _coarse(P, self.coarse, self.rig, twins, cfg, coarse_cfg, self.seed)
        ranked = [h for h in ranked if np.degrees((best.inv() * Rotation.from_quat(h[1])).magnitude())
                  > cfg.distinct_deg]
        out = list(refined)
        for _, q, r in _distinct(ranked, cfg.n_twins, cfg.distinct_deg):
            res, fs = register(P_all, self.fine, self.rig, q, r, self.icp_config, 1000, passes=2)
            if res.ok:
                out.append((_score(fs, P_all, res.q_TC, res.r_CT_C, cfg.truncation), res.q_TC, res.r_CT_C))
        out.sort(key=lambda h: h[0])
        return out
