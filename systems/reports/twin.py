"""A system as plain blocks in this process; its plant and controller on true states.

Scenario C compares the Δv its vision loop spends with what the same
manoeuvre costs on true states. Rather than a second FMU run, the report
builds the dynamics and controller blocks from the system's own parameter
values and runs them through the same master (:mod:`rpo.systems.master.inprocess`),
the truth wired by the same function as ``nutating_follow_truth.ssd``
(:func:`rpo.systems.wiring.connect_truth_feedback`).
"""

from __future__ import annotations

from rpo.blocks.controller import ControllerBlock
from rpo.blocks.dynamics import DynamicsBlock
from rpo.systems.master.inprocess import BlockSystem, simulate_blocks
from rpo.systems.master.options import RunOptions
from rpo.systems.reports.common import block_params
from rpo.systems.wiring import connect_truth_feedback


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
    s.stepping_order = list(getattr(structure, "stepping_order", []))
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
    connect_truth_feedback(s)
    stop = structure.stop_time if stop_time is None else stop_time
    return simulate_blocks(s, RunOptions(stop_time=stop, record=record))
