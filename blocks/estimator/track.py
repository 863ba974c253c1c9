"""Track state: lost, acquiring or tracking, and when to acquire.

The estimator is in one of three states (output ``track_state``):

* ``ACQUIRING`` (1): no trusted estimate yet, at the start or after a track
  loss; the next usable image runs the global acquisition
  (:mod:`rpo.blocks.estimator.acquisition`);
* ``TRACKING`` (2): the filters were (re)initialised from an accepted
  acquisition, or from a reliable tracking measurement when acquisition is
  off, and the track has not been lost since;
* ``LOST`` (0): the latest acquisition found no unambiguous pose (too few
  points, a near-symmetric view); every new image tries again.

Track loss (back to ``ACQUIRING``): ``max_unreliable`` consecutive unreliable
measurements while tracking, or no image captured for more than ``blackout_s``
(a blackout: the prediction over the gap is not trusted, the target kept
tumbling; the state changes as soon as the gap exceeds it, so the controller
holds safe during a long blackout). ``est_valid`` is False unless tracking, so the
controller's safe mode holds while the state is not ``TRACKING``.

The first image after an acquisition checks the rate: the tracking
measurement from the prediction is used when it passes the filters' gates;
otherwise (a fast tumble the rate guess could not predict) that image is
acquired too, and the rate is set from the two acquired attitudes
(:meth:`rpo.blocks.estimator.fusion.Fusion.fuse`).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ACQUIRING", "LOST", "TRACKING", "TrackConfig", "TrackMonitor"]

LOST, ACQUIRING, TRACKING = 0, 1, 2
STATE_NAMES = {LOST: "lost", ACQUIRING: "acquiring", TRACKING: "tracking"}


@dataclass(frozen=True)
class TrackConfig:
    """When the track is lost (see the module docstring).

    Parameters
    ----------
    acquisition : bool
        Acquire globally at the start and after a loss (False: the paper's
        tracking from the prior only; ``ACQUIRING`` then lasts until a
        reliable tracking measurement).
    max_unreliable : int
        Consecutive unreliable measurements that lose the track, >= 1.
    blackout_s : float
        Longest gap between images that keeps the track [s], > 0.
    """

    acquisition: bool = True
    max_unreliable: int = 4
    blackout_s: float = 20.0


class TrackMonitor:
    """The track state machine (module docstring).

    Parameters
    ----------
    config : TrackConfig
        Loss criteria.
    """

    def __init__(self, config: TrackConfig) -> None:
        self.config = config
        self.state = ACQUIRING
        self.unreliable = 0  # consecutive unreliable measurements while tracking
        self.rate_check = False  # the next image checks the rate guessed at an acquisition
        self.t_last_image: float | None = None
        self.reason = "start"

    def on_image(self, t_capture: float) -> str:
        """How to measure a new image captured at ``t_capture`` [s].

        Returns
        -------
        str
            ``"acquire"`` (global acquisition), ``"rate"`` (track, acquire if
            the prediction fails) or ``"track"``.
        """
        gap = None if self.t_last_image is None else t_capture - self.t_last_image
        self.t_last_image = t_capture
        if self.state == TRACKING and gap is not None and gap > self.config.blackout_s:
            self._lose(f"blackout: no image for {gap:.1f} s > {self.config.blackout_s:g} s")
        if self.state != TRACKING:
            return "acquire" if self.config.acquisition else "track"
        return "rate" if self.rate_check and self.config.acquisition else "track"

    def on_time(self, t: float) -> None:
        """Lose the track at ``t`` [s] when no image was captured for over ``blackout_s``."""
        if self.state == TRACKING and self.t_last_image is not None \
                and t - self.t_last_image > self.config.blackout_s + 1e-9:
            self._lose(f"blackout: no image since t = {self.t_last_image:g} s (> {self.config.blackout_s:g} s)")

    def on_fused(self, kind: str, reliable: bool, reason: str, initialised: bool = False) -> None:
        """Update the state after a measurement of ``kind`` was classified.

        Parameters
        ----------
        kind : str
            ``"acquire"``, ``"rate"`` or ``"track"`` (how it was measured).
        reliable : bool
            It was reliable and fused.
        reason : str
            Its classification (kept for the state's reason).
        initialised : bool
            The filters were (re)initialised from it with the rate guess:
            the next image checks the rate.
        """
        if kind == "acquire":
            self.state = TRACKING if reliable else LOST
            self.unreliable, self.rate_check = 0, reliable
            self.reason = "acquired" if reliable else f"acquisition failed: {reason}"
        elif self.state != TRACKING:
            if reliable:  # acquisition off: a reliable tracking measurement starts the track
                self.state, self.unreliable, self.reason = TRACKING, 0, "tracking from the prior"
        elif reliable:
            self.unreliable = 0
            self.rate_check = initialised and kind == "track"
        else:
            self.unreliable += 1
            if self.unreliable >= self.config.max_unreliable:
                self._lose(f"{self.unreliable} consecutive unreliable measurements ({reason})")

    def _lose(self, reason: str) -> None:
        self.state, self.unreliable, self.rate_check, self.reason = ACQUIRING, 0, False, reason
