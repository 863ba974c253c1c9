"""Reports of the shipped systems (registered with :mod:`systems.reports`)."""
