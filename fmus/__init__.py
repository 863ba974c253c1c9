"""Thin pythonfmu wrappers, one per block, and the build of ``.fmu`` files."""
