"""Campaign progress: done / failed / ETA, a bar on a terminal, plain lines otherwise."""

from __future__ import annotations

import sys
import time
from typing import Any, Mapping

__all__ = ["Progress"]

_LINE_EVERY_S = 10.0  # plain-line mode: at most one line per this many seconds (plus the last)


class Progress:
    """Count finished runs and show them.

    Parameters
    ----------
    name : str
        The campaign's name.
    total : int
        Runs in the campaign.
    done : int
        Runs already finished (``--resume``).
    enabled : bool
        Show anything at all.
    """

    def __init__(self, name: str, total: int, done: int = 0, enabled: bool = True) -> None:
        self.name, self.total, self.done, self.enabled = name, total, done, enabled
        self.start_done, self.failed, self.timeouts = done, 0, 0
        self.t0 = self._last = time.monotonic()
        self._bar = None
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=done, desc=name, unit="run", file=sys.stderr)

    def say(self, text: str) -> None:
        """One line for the user (above the bar)."""
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.write(f"rpo campaign: {text}", file=sys.stderr)
        else:
            print(f"rpo campaign: {text}", file=sys.stderr, flush=True)

    def update(self, row: Mapping[str, Any]) -> None:
        """A run finished."""
        self.done += 1
        self.failed += row.get("status") == "failed"
        self.timeouts += row.get("status") == "timeout"
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.set_postfix_str(f"failed {self.failed}, timeout {self.timeouts}", refresh=False)
            self._bar.update(1)
        elif time.monotonic() - self._last >= _LINE_EVERY_S and self.done < self.total:  # close() says the last
            self._last = time.monotonic()
            print(f"rpo campaign: {self.name}: {self.line()}", file=sys.stderr, flush=True)

    def line(self) -> str:
        """``12/100 done, 1 failed, 0 timeout, ETA 3m20s``."""
        ran, left = self.done - self.start_done, self.total - self.done
        eta = (time.monotonic() - self.t0) / ran * left if ran else float("nan")
        when = "--" if eta != eta else f"{int(eta // 60)}m{int(eta % 60):02d}s"
        return f"{self.done}/{self.total} done, {self.failed} failed, {self.timeouts} timeout, ETA {when}"

    def close(self) -> None:
        """Close the bar and print the final count."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        if self.enabled:
            print(f"rpo campaign: {self.name}: {self.line()}", file=sys.stderr, flush=True)
