"""Helpers shared by the sub-commands: JSON output, progress on stderr, output folder."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np


def _json_default(value):
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating,)):
        return float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def print_json(obj) -> None:
    """Print ``obj`` as JSON on stdout (and nothing else)."""
    json.dump(obj, sys.stdout, indent=2, default=_json_default)
    sys.stdout.write("\n")


def print_key_values(values: dict, keys, width: int = 24) -> None:
    """Print ``key value`` lines (floats to 4 significant digits) for a readable summary."""
    for key in keys:
        value = values[key]
        print(f"  {key:<{width}} {value:.4g}" if isinstance(value, float) else f"  {key:<{width}} {value}")


def log(message: str) -> None:
    """Write a progress or log line to stderr."""
    print(message, file=sys.stderr, flush=True)


def out_dir(path: str | None) -> Path | None:
    """Create (if needed) and return the ``--out`` folder, or None."""
    if path is None:
        return None
    folder = Path(path)
    folder.mkdir(parents=True, exist_ok=True)
    return folder


class Progress:
    """A minimal progress bar on stderr (no extra dependency).

    Parameters
    ----------
    total : int
        Number of items expected.
    label : str
        Text shown before the bar.
    enabled : bool
        When False nothing is printed (e.g. stderr is not wanted).
    """

    def __init__(self, total: int, label: str = "", enabled: bool = True):
        self.total = max(int(total), 1)
        self.label = label
        self.enabled = enabled
        self.count = 0
        self.start = time.perf_counter()
        self._last = 0.0

    def update(self, n: int = 1) -> None:
        self.count += n
        now = time.perf_counter()
        if self.enabled and (now - self._last > 0.5 or self.count >= self.total):
            self._last = now
            frac = min(self.count / self.total, 1.0)
            bar = "#" * int(30 * frac)
            elapsed = now - self.start
            print(
                f"\r{self.label} [{bar:<30}] {self.count}/{self.total} {elapsed:6.1f} s",
                end="",
                file=sys.stderr,
                flush=True,
            )

    def close(self) -> None:
        if self.enabled:
            print(file=sys.stderr, flush=True)
