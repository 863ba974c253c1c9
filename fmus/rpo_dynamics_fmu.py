"""FMU of the orbital and attitude dynamics (blocks.dynamics, paper section 3, Fig. 9)."""

import ctypes

from blocks.dynamics import DynamicsBlock
from fmus._expose import BlockFmu

# pythonfmu 0.7 re-executes this script at every fmi2Instantiate and releases one
# reference to its globals each time it does (a Py_DECREF on the borrowed result of
# PyModule_GetDict in findClass, PySlaveInstance.cpp). A script whose globals nothing
# else holds (no function defined in it) is freed at the second instantiation in one
# process, and the third call segfaults. Take one reference per execution to balance it.
ctypes.pythonapi.Py_IncRef(ctypes.py_object(globals()))


class RpoDynamics(BlockFmu):
    """Co-simulation slave around :class:`~blocks.dynamics.DynamicsBlock`."""

    block_class = DynamicsBlock
