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
from rpo.systems.reports.common import error_rows, image_rows, timing_rows, vector, write_summary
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
        The replay system run (its name titles the summary).
    result : RunResult
        The run: ``samples`` with the ``replay.*`` truth and the
        ``estimator.*`` outputs, ``wall_time`` and ``real_time_factor``.
    out_dir : Path
        Where the summary and the figure go.
    observers : sequence
        Unused (the registry's writer signature).

    Returns
    -------
    dict
        The summary values.
    """
    s = result.samples
    e = replay_errors(s)
    judged = "vs the index's truth"
    rows = {"simulated_time": ("simulated [s]", float(s["time"][-1])),
            **error_rows("position", "m", e["pos_m"], judged), **error_rows("attitude", "deg", e["att_deg"], judged),
            **image_rows(s), **timing_rows(result)}
    summary = write_summary(out_dir, f"estimator on recorded images ({structure.name})", rows)["values"]
    if e["judged"].any():  # the shared figure reads the truth under the plant's names
        # only the judged samples: between captures the index's truth is held while the estimate
        # moves with the target, and that difference (a sawtooth of |omega| x age) is no error
        truth = recfunctions.rename_fields(s[e["judged"]], _TRUTH)
        estimate_vs_truth(truth, Path(out_dir) / "estimate_vs_truth.png",
                          "Estimator on recorded images: estimate minus the index's truth, "
                          "after each fused image")
    return summary
