"""A system as plain blocks in this process; its plant and controller on true states.

Scenario C compares the Δv its vision loop spends with what the same
manoeuvre costs on true states. Rather than a second FMU run, the report
builds the dynamics and controller blocks from the system's own parameter
values and runs them through the same master (:mod:`rpo.systems.master.inprocess`),
the truth wired in exactly as ``nutating_follow_truth.ssd`` wires it.
"""

from __future__ import annotations

import numpy as np

from rpo.blocks.controller import ControllerBlock
from rpo.blocks.dynamics import DynamicsBlock
from rpo.systems.master.inprocess import BlockSystem, simulate_blocks
from rpo.systems.master.options import RunOptions

TRUTH = ("r_CT_C", "v_TC_C", "q_TC", "omega_IT_T")


def block_params(spec, raw: dict) -> dict:
    """Block parameters from FMI start values (vectors re-assembled from ``name[i]``).

    Parameters
    ----------
    spec : BlockSpec
        The block's declaration.
    raw : dict
        A component's parameter values by FMI scalar name.

    Returns
    -------
    dict
        Values by parameter name, for the block's constructor; parameters
        the system does not set are left out (their defaults apply).
    """
    out = {}
    for p in spec.params:
        if p.size == 1 and p.name in raw:
            out[p.name] = raw[p.name]
        elif p.size > 1 and f"{p.name}[1]" in raw:
            vals = list(np.atleast_1d(p.default_value()))
            for k in range(p.size):
                vals[k] = raw.get(f"{p.name}[{k + 1}]", vals[k])
            out[p.name] = vals
    return out


def plain_system(structure) -> BlockSystem:
    """Every component of a system as its plain block, wired as the system is.

    Parameters
    ----------
    structure : SystemStructure
        A system of the project's FMUs (``dynamics``, ``camera``,
        ``estimator``, ``controller``), its parameter values and steps used.

    Returns
    -------
    BlockSystem
        Run it with :func:`~rpo.systems.master.inprocess.simulate_blocks`:
        the same master and numbers as the FMUs, without FMI, so a test or a
        debugger sees the blocks themselves.
    """
    from rpo.blocks.estimator.block import VisionEstimatorBlock  # the vision blocks load only when asked
    from rpo.renderer.block import CameraBlock

    classes = {"dynamics": DynamicsBlock, "camera": CameraBlock, "estimator": VisionEstimatorBlock,
               "controller": ControllerBlock}
    s = BlockSystem(structure.name, base_step=structure.base_step, stop_time=structure.stop_time)
    for c in structure.components:
        cls = classes[c.name]
        s.add(c.name, cls(block_params(cls.spec, c.params)), structure.step_of(c))
    s.initialization_order = list(structure.initialization_order)
    s.connections.extend(structure.connections)
    return s


def truth_twin(structure, stop_time: float | None = None, record=None):
    """Run the system's dynamics and controller on true states.

    Parameters
    ----------
    structure : SystemStructure
        A system with ``dynamics`` and ``controller`` components (their
        parameter values are used; the steps are theirs too).
    stop_time : float, optional
        End of the run [s] (default: the system's).
    record : sequence of str, optional
        Variables to record (default: all).

    Returns
    -------
    RunResult
        The in-process run's samples (same variable names as the FMUs).
    """
    dyn_c, ctl_c = structure.component("dynamics"), structure.component("controller")
    s = BlockSystem(f"{structure.name}_truth", base_step=structure.base_step)
    s.add("dynamics", DynamicsBlock(block_params(DynamicsBlock.spec, dyn_c.params)), structure.step_of(dyn_c))
    s.add("controller", ControllerBlock(block_params(ControllerBlock.spec, ctl_c.params)), structure.step_of(ctl_c))
    for name in TRUTH:
        s.connect(f"dynamics.{name}", f"controller.{name}")
    s.connect("dynamics.omega_gyro_C", "controller.omega_IC_C")
    for name in ("F_C", "T_C"):
        s.connect(f"controller.{name}", f"dynamics.{name}")
    stop = structure.stop_time if stop_time is None else stop_time
    return simulate_blocks(s, RunOptions(stop_time=stop, record=record))
