"""Helpers shared by the sub-commands: JSON output, progress on stderr, output folder."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

__all__ = ["print_json", "print_key_values", "log", "out_dir", "Progress"]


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
    """Print ``obj`` as JSON on stdout (and nothing else).

    Parameters
    ----------
    obj : object
        JSON-serialisable data; numpy scalars and arrays and paths are converted.
    """
    json.dump(obj, sys.stdout, indent=2, default=_json_default)
    sys.stdout.write("\n")


def print_key_values(values: dict, keys, width: int = 24) -> None:
    """Print ``key value`` lines (floats to 4 significant digits) for a readable summary.

    Parameters
    ----------
    values : dict
        The summary.
    keys : iterable of str
        Keys of ``values`` to print, in order.
    width : int
        Width of the key column [characters].
    """
    for key in keys:
        value = values[key]
        print(f"  {key:<{width}} {value:.4g}" if isinstance(value, float) else f"  {key:<{width}} {value}")


def log(message: str) -> None:
    """Write a progress or log line to stderr.

    Parameters
    ----------
    message : str
    """
    print(message, file=sys.stderr, flush=True)


def out_dir(path: str | None) -> Path | None:
    """Create (if needed) and return the ``--out`` folder.

    Parameters
    ----------
    path : str or None
        The ``--out`` argument.

    Returns
    -------
    pathlib.Path or None
        None when no folder was asked for.
    """
    if path is None:
        return None
    folder = Path(path)
    folder.mkdir(parents=True, exist_ok=True)
    return folder


class Progress:
    """A progress bar on stderr (tqdm), silent when disabled.

    Parameters
    ----------
    total : int
        Number of items expected.
    label : str
        Text shown before the bar.
    enabled : bool
        When False nothing is printed (``--no-progress``, or ``--json`` runs).
    """

    def __init__(self, total: int, label: str = "", enabled: bool = True):
        self._bar = tqdm(total=max(int(total), 1), desc=label, disable=not enabled, file=sys.stderr,
                         mininterval=0.5, dynamic_ncols=True)

    def update(self, n: int = 1) -> None:
        """Advance the bar by ``n`` items.

        Parameters
        ----------
        n : int
            Items finished since the last call.
        """
        self._bar.update(n)

    def close(self) -> None:
        """End the bar (its line stays on stderr); calling it twice is harmless."""
        self._bar.close()
