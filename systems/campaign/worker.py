"""The run process: ``python -m rpo.systems.campaign.worker`` runs cases in its main thread.

Why a process of its own: pythonfmu FMUs share one interpreter per process
and must be driven from a process's main thread (driving them from another
thread corrupts the heap at exit), while a Dask worker runs its tasks in a
thread pool. So each Dask worker keeps one of these processes
(:class:`~rpo.systems.campaign.execute.RunProcess`) and sends it one case at
a time: one JSON line in on stdin, one JSON row out. It stays alive across
runs, so the imports and the FMU bundle's extraction are paid once, not per
run, and is replaced every few dozen runs to keep memory flat. It exits when
its stdin closes (its Dask worker ended, or was killed).
"""

from __future__ import annotations

import json
import os
import sys

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small matrices: threads only slow them down
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")


def main() -> int:
    """Serve cases from stdin until it closes; return the exit status."""
    # the protocol gets its own copy of stdout; anything an FMU or a library prints goes to stderr
    protocol = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    from rpo.systems.campaign.runner import run_case

    for line in sys.stdin:
        if not line.strip():
            continue
        row = run_case(json.loads(line))
        protocol.write(json.dumps(row, allow_nan=True) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
