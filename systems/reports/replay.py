"""The replay report: an open-loop estimator run on recorded pairs, against the index's truth.

A fixed image sequence cannot respond to control, so a replay closes no loop
(``docs/images.md``); what it can show is how well the estimator recovers the
pose from those images. Where the index gives the truth (``replay.truth_known``:
a CG recording, or a lab with a motion-capture reference) the errors are
judged over the samples with a valid estimate; without it the summary gives
the counts only.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.lib import recfunctions

from rpo.blocks.frames import angle_between
from rpo.systems.reports.common import reliable_count, vector, write_summary
from rpo.systems.reports.estimate import estimate_vs_truth

_TRUTH = {f"replay.{name}[{i}]": f"dynamics.{name}[{i}]" for name, n in (("r_CT_C", 3), ("q_TC", 4))
          for i in range(1, n + 1)}


def replay_errors(s: np.ndarray) -> dict[str, np.ndarray]:
    """Estimate minus the index's truth, where both exist.

    Parameters
    ----------
    s : structured ndarray
        Recorded results of ``replay.ssd`` (``replay.*`` and ``estimator.*``).

    Returns
    -------
    dict
        ``judged`` (N,) bool; ``pos_m`` [m] and ``att_deg`` [deg] over the
        judged samples: the first sample after each image was fused (the
        truth is known at capture times only; the estimate there is
        predicted at most one estimator step past the capture), with a
        valid estimate and the truth known.
    """
    fused = np.zeros(len(s), dtype=bool)
    fused[1:] = np.diff(s["estimator.images_processed"]) > 0
    judged = fused & (s["estimator.est_valid"] > 0.5) & (s["replay.truth_known"] > 0.5)
    pos = np.linalg.norm(vector(s, "estimator.r_CT_C_est") - vector(s, "replay.r_CT_C"), axis=1)
    q_est, q_true = vector(s, "estimator.q_TC_est", 4), vector(s, "replay.q_TC", 4)
    att = np.array([np.degrees(angle_between(a, b)) for a, b in zip(q_est[judged], q_true[judged])])
    return {"judged": judged, "pos_m": pos[judged], "att_deg": att.reshape(-1)}


def replay_report(structure, result, out_dir: Path, observers=()) -> dict:
    """Write summary.txt/.json and, with truth, ``estimate_vs_truth.png`` into ``out_dir``.

    Parameters
    ----------
    structure : SystemStructure
        The system run.
    result : RunResult
        Its recorded results.
    out_dir : Path
        Output folder.
    observers : sequence
        Unused (the registry's writer signature).

    Returns
    -------
    dict
        The summary values.
    """
    s = result.samples
    e = replay_errors(s)
    n_img = int(s["estimator.images_processed"][-1])
    reliable = reliable_count(s)
    rows = {"simulated_time": ("simulated [s]", float(s["time"][-1]))}
    for what, unit, x in (("position", "m", e["pos_m"]), ("attitude", "deg", e["att_deg"])):
        stats = np.percentile(x, [50, 95, 100]).tolist() if x.size else [float("nan")] * 3
        for stat, value in zip(("median", "p95", "max"), stats):
            rows[f"est_{what}_error_{stat}"] = (f"{what} error vs the index's truth, {stat} [{unit}]", value)
    rows.update({
        "images_processed": ("images processed", n_img),
        "measurements_reliable": ("measurements reliable", reliable),
        "measurements_unreliable": ("measurements unreliable", n_img - reliable),
        "wall_time": ("wall time [s]", result.wall_time),
        "real_time_factor": ("real-time factor", result.real_time_factor),
    })
    summary = write_summary(out_dir, f"estimator on recorded images ({structure.name})", rows)["values"]
    if e["judged"].any():  # the shared figure reads the truth under the plant's names
        truth = recfunctions.rename_fields(s, _TRUTH)
        estimate_vs_truth(truth, Path(out_dir) / "estimate_vs_truth.png",
                          "Estimator on recorded images: estimate minus the index's truth")
    return summary
