"""The shipped systems, built with the Python API and written as ``.ssd`` files.

``python -m systems.library`` rewrites ``systems/*.ssd`` from these functions;
a test checks that the committed files are what the functions write, so the
Python description and the files never drift apart. Each parameter that the
paper leaves open carries a note: it becomes an XML comment beside the value
in the ``.ssd`` (the scenario file documents its own numbers).
"""

from __future__ import annotations

from pathlib import Path

from fmus.build import DEFAULT_OUT
from systems.ssp import write_ssd
from systems.structure import SystemStructure

SYSTEMS = Path(__file__).resolve().parent
FMU = {name: DEFAULT_OUT / f"{cls}.fmu" for name, cls in
       (("dynamics", "RpoDynamics"), ("camera", "RpoCamera"), ("estimator", "RpoEstimator"),
        ("controller", "RpoController"))}

# the scenario numbers shared by the systems, with why each was chosen
ORBIT = {
    "altitude_m": (500e3, "LEO debris band; the paper gives no orbit: 500 km circular, n = 1.107e-3 rad/s"),
    "inclination_rad": (0.9005898940290741, "51.6 deg, a typical LEO inclination (affects J2 only)"),
}


def free_drift() -> SystemStructure:
    """Dynamics alone: the chaser released 18 m along-track from the target."""
    s = SystemStructure("free_drift", base_step=0.1, stop_time=1200.0)
    dyn = s.add("dynamics", FMU["dynamics"], 0.1)
    _set(dyn, ORBIT)
    _set(dyn, {
        "r_TC_H0": ([0.0, 18.0, 0.0], "released 18 m along-track (+Y_H) of the target, at rest in {H}: "
                                      "a CW equilibrium, so it drifts only through nonlinearity and J2"),
        "j2_on": (True, "J2 on: the differential J2 drift is what a free-drift run should show"),
    })
    return s


def _set(component, values: dict) -> None:
    for name, (value, note) in values.items():
        if isinstance(value, (list, tuple)):
            for i, v in enumerate(value, start=1):
                component.params[f"{name}[{i}]"] = v
        else:
            component.params[name] = value
        component.notes[name] = note


BUILDERS = {"free_drift": free_drift}


def write_all(folder: Path = SYSTEMS) -> list[Path]:
    """Write every shipped system into ``folder`` (FMU paths relative to it)."""
    return [write_ssd(build(), Path(folder) / f"{name}.ssd") for name, build in BUILDERS.items()]


if __name__ == "__main__":
    for path in write_all():
        print(f"wrote {path}")
