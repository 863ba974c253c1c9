"""BlockFmu in FMI initialisation mode: outputs follow what a master sets there.

libcosim exchanges values between slaves in initialisation mode (it reads
outputs, hands them to the connected inputs, reads again) before any slave
leaves it; the rpo master sets the inputs and reads only after leaving. Both
must see outputs computed from the values set, and the block initialised no
more often than those values change.
"""

import numpy as np
import pytest

from rpo.blocks.controller import ControllerBlock


@pytest.fixture
def controller(monkeypatch):
    from rpo.fmus.rpo_controller_fmu import RpoController

    calls = []
    initialize = ControllerBlock.initialize

    def counted(self, t0, u):
        calls.append(t0)
        return initialize(self, t0, u)

    monkeypatch.setattr(ControllerBlock, "initialize", counted)
    fmu = RpoController(instance_name="ctl", resources=".")
    vrs = {v.name: v.value_reference for v in fmu.vars.values()}
    fmu.setup_experiment(0.0, None, None)
    return fmu, vrs, calls


def test_outputs_read_in_initialization_mode_follow_inputs_and_parameters(controller):
    fmu, vrs, calls = controller
    fmu.enter_initialization_mode()
    theta, s_p = vrs["theta_LOS"], vrs["S_p[3]"]
    fmu.set_real([vrs["r_CT_C[3]"]], [-1.0])  # 1 m off the reference (0, -18, 0)
    assert fmu.get_real([theta]) == pytest.approx([np.arctan2(1.0, 18.0)], rel=1e-12)
    fmu.set_real([vrs["r_CT_C[3]"]], [-2.0])  # as libcosim's next exchange would
    assert fmu.get_real([theta]) == pytest.approx([np.arctan2(2.0, 18.0)], rel=1e-12)
    fmu.get_boolean([vrs["safe_mode"]])  # same values: no new initialisation
    assert len(calls) == 2
    fmu.set_real([vrs["k_p"]], [0.1])  # a parameter: the block is built again from it
    assert fmu.get_real([s_p]) == pytest.approx([0.2], rel=1e-12)  # k_p * 2 m
    fmu.exit_initialization_mode()  # nothing changed since the last read
    assert len(calls) == 3
    assert fmu.do_step(0.0, 0.1) is True


def test_a_master_that_reads_only_after_initialization_initializes_once(controller):
    fmu, vrs, calls = controller
    fmu.enter_initialization_mode()
    fmu.set_real([vrs["r_CT_C[3]"], vrs["k_p"]], [-1.0, 0.1])
    fmu.exit_initialization_mode()
    assert calls == [0.0]
    assert fmu.get_real([vrs["S_p[3]"]]) == pytest.approx([0.1], rel=1e-12)
