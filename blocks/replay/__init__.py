"""Recorded stereo pairs in the loop: the replay camera and its folder format.

* :mod:`~rpo.blocks.replay.sequence` - the folder (``index.csv``, the
  calibration, PNG pairs), read and checked;
* :mod:`~rpo.blocks.replay.block` - :class:`ReplayBlock`, the camera that
  publishes them (``fmus/rpo_replay_fmu.py``).
"""

from rpo.blocks.replay.block import SPEC, ReplayBlock, end_of_sequence
from rpo.blocks.replay.sequence import Frame, Sequence, SequenceError, load_pair, read_sequence

__all__ = ["SPEC", "ReplayBlock", "end_of_sequence", "Frame", "Sequence", "SequenceError", "load_pair",
           "read_sequence"]
