"""Camera images kept during a run, for the figures drawn after it.

:class:`ImageGrabber` watches the camera FMU's steps and keeps the image
strings of the steps that start at the wanted times; :func:`image_grabbers`
is the observer factory the proximity and motion-estimation reports register.
"""

from __future__ import annotations

import numpy as np

from rpo.systems.master.observers import Observer

FIG14_TIMES = (5.0, 450.0, 700.0, 750.0, 1000.0)  # the paper's Fig. 14 panels [s]


class ImageGrabber(Observer):
    """Keep the camera's image strings produced by the steps that start at given times."""

    def __init__(self, component: str = "camera", times=FIG14_TIMES, step: float = 5.0) -> None:
        self.component, self.step = component, step
        self.wanted = {round(t / step) * step for t in times}
        self.images: dict[float, tuple[str, str]] = {}

    def on_step(self, component, t_end, view):
        """Keep ``img_left``/``img_right`` if this step of the camera started at a wanted time."""
        t_start = round(t_end - self.step, 6)
        if component == self.component and any(abs(t_start - w) < 1e-6 for w in self.wanted):
            left, right = view.get("img_left", "img_right")  # a read-only SlaveView; strings as str
            self.images[t_start] = (left, right)


def fig14_times(structure) -> tuple[float, ...]:
    """Image times [s] of a system's figure: six over a motion-estimation run, else Fig. 14's."""
    if structure.name.startswith("motion_estimation"):
        stop = structure.stop_time or 100.0
        return tuple(np.linspace(0.0, stop, 6).round(0))
    return FIG14_TIMES


def image_grabbers(structure) -> list[ImageGrabber]:
    """Observer factory: one :class:`ImageGrabber` on the system's camera.

    Parameters
    ----------
    structure : SystemStructure
        A system with a ``camera`` component.

    Returns
    -------
    list of ImageGrabber
    """
    step = structure.step_of(structure.component("camera"))
    last = (structure.stop_time or 0.0) - step  # the last picture is taken one camera step before the end
    return [ImageGrabber("camera", [min(t, last) for t in fig14_times(structure)], step)]


def grabbed_images(observers) -> dict[float, tuple[str, str]] | None:
    """The images of the first observer that kept any (``None`` without one)."""
    return next((o.images for o in observers if hasattr(o, "images")), None)


def with_grabbed_images(report):
    """The registry's writer for a report that draws the images grabbed during the run.

    Parameters
    ----------
    report : callable
        ``report(structure, result, out_dir, images)``, e.g.
        :func:`rpo.systems.reports.proximity.proximity_report`.

    Returns
    -------
    callable
        ``write(structure, result, out_dir, observers=())``: ``report`` with the
        images of the first observer that kept any (see :func:`grabbed_images`).
    """
    def write(structure, result, out_dir, observers=()):
        return report(structure, result, out_dir, grabbed_images(observers))
    write.__name__ = write.__qualname__ = f"{report.__name__}_with_images"
    return write

