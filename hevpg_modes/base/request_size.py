"""Sizes of requests, estimated from their inputs and checked before any work.

Two families live here, the one home of request sizes (docs/errors.md, "Sizes checked before work"):

* the enumeration's PG count and links (:func:`check_request_size`);
* the named limits of :data:`LIMITS` -- clutch states of a topology, memory
  of a DP, steps of a simulation -- each estimated by a function of this
  module from numbers its caller knows before allocating, and checked by the
  one function :func:`check_size`.  A limit is lifted by its command-line
  option, by its environment variable, or for a block of code by
  :func:`size_limits`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from hevpg_modes.errors import EnumerationError, OptionError, RequestTooLargeError

__all__ = ["SUPPORTED_PGS", "estimated_states_per_layout", "check_request_size",
           "SizeLimit", "LIMITS", "GIB", "SIM_STEP_BYTES", "limit_of", "size_limits", "check_size",
           "clutch_states", "dp_memory_bytes", "simulation_steps", "simulation_memory_bytes",
           "check_clutch_states", "check_simulation_size", "SCREEN_DESIGN_BYTES", "screen_space_memory_bytes",
           "SCREEN_MODE_STEP_BYTES", "check_screen_modes_size",
           "check_screen_space_size"]

#: One gibibyte [bytes].
GIB = 2**30
#: Bytes of one step of a simulation: the recorder's table (its columns plus battery power and SoC trace,
#: float64), about as much again for the result frame, and once more for derived and written columns.
SIM_STEP_BYTES = 3 * (29 + 2) * 8


@dataclass(frozen=True)
class SizeLimit:
    """A named limit on the size of a request.

    Attributes
    ----------
    name : str
        Key in :data:`LIMITS`.
    unit : str
        Unit of the estimate and of the limit, as the message says it.
    default : float
        The limit when neither the option nor the environment variable is given.
    option : str
        Command-line option that lifts it.
    env : str
        Environment variable that lifts it (read at each check).
    """

    name: str
    unit: str
    default: float
    option: str
    env: str


#: The named limits.  Clutch states: 2^12 (the bundled presets need at most 2^4 = 16); memory:
#: 4 GiB, fixed rather than a fraction of the machine's memory so that a run refused on one machine
#: is refused on every machine (the estimate counts the dominant arrays; the process needs more);
#: simulation steps: 5 million (about 14 h of driving at the default 10 ms, an hour or more of run time).
LIMITS: dict[str, SizeLimit] = {
    "clutch_states": SizeLimit("clutch_states", "clutch states", 2**12, "--max-states", "HEVPG_MAX_STATES"),
    "memory_gib": SizeLimit("memory_gib", "GiB", 4.0, "--max-memory-gib", "HEVPG_MAX_MEMORY_GIB"),
    "sim_steps": SizeLimit("sim_steps", "steps", 5_000_000, "--max-steps", "HEVPG_MAX_STEPS"),
}

_OVERRIDES: dict[str, float] = {}


def limit_of(name: str) -> float:
    """The limit in force: set by :func:`size_limits`, else its environment variable, else its default.

    Parameters
    ----------
    name : str
        A key of :data:`LIMITS`.

    Returns
    -------
    float
        In the limit's unit.

    Raises
    ------
    OptionError
        The environment variable is not a positive number.
    """
    limit = LIMITS[name]
    if name in _OVERRIDES:
        return _OVERRIDES[name]
    text = os.environ.get(limit.env)
    if text is None or not text.strip():
        return float(limit.default)
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise OptionError(f"{limit.env}={text!r} must be a positive number ({limit.unit})")
    return value


@contextmanager
def size_limits(**limits: float | None) -> Iterator[None]:
    """Set limits of :data:`LIMITS` for the ``with`` block (a value of None keeps the one in force).

    Parameters
    ----------
    **limits : float or None
        ``clutch_states=...``, ``memory_gib=...``, ``sim_steps=...``.

    Yields
    ------
    None

    Raises
    ------
    OptionError
        An unknown name or a value that is not a positive number.
    """
    given = {name: value for name, value in limits.items() if value is not None}
    for name, value in given.items():
        if name not in LIMITS:
            raise OptionError(f"unknown size limit {name!r}; known: {', '.join(LIMITS)}")
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise OptionError(f"{LIMITS[name].option} must be a positive number, got {value!r}")
    saved = dict(_OVERRIDES)
    _OVERRIDES.update({name: float(value) for name, value in given.items()})
    try:
        yield
    finally:
        _OVERRIDES.clear()
        _OVERRIDES.update(saved)


def check_size(name: str, estimate: float, what: str, reduce: str = "", limit: float | None = None) -> None:
    """Refuse, before any work, a request whose estimate is above the named limit.

    Parameters
    ----------
    name : str
        A key of :data:`LIMITS`.
    estimate : float
        The request's size, in the limit's unit.
    what : str
        The request and how its size follows from the inputs, for the message.
    reduce : str
        How the request could be made smaller, for the message (e.g. ``"raise --dt"``).
    limit : float, optional
        The limit (default: :func:`limit_of`).

    Raises
    ------
    RequestTooLargeError
        One line: the estimate, the limit, and the option and environment variable that lift it.
    """
    spec = LIMITS[name]
    bound = limit_of(name) if limit is None else float(limit)
    if estimate <= bound:
        return
    shown, top = ((f"{estimate:,.1f}", f"{bound:g}") if spec.unit == "GiB"
                  else (f"{estimate:,.0f}", f"{bound:,.0f}"))
    hint = f"{reduce}, or lift" if reduce else "lift"
    raise RequestTooLargeError(
        f"{what}: about {shown} {spec.unit}, above the limit of {top} {spec.unit}; "
        f"{hint} the limit with {spec.option} N (or {spec.env}=N)"
    )


def clutch_states(n_clutches: int) -> int:
    """Clutch states of a topology: every subset of its clutches, ``2 ** n_clutches``.

    Parameters
    ----------
    n_clutches : int

    Returns
    -------
    int
    """
    return 2 ** int(n_clutches)


def check_clutch_states(n_clutches: int, topology: str, limit: float | None = None) -> None:
    """Refuse to classify a topology with more clutch states than the ``clutch_states`` limit.

    Parameters
    ----------
    n_clutches : int
        Clutches of the topology.
    topology : str
        Its name, for the message.
    limit : float, optional
        Default: :func:`limit_of` ``("clutch_states")``.

    Raises
    ------
    RequestTooLargeError
    """
    check_size("clutch_states", clutch_states(n_clutches),
               f"topology {topology!r} has {n_clutches} clutches, 2^{n_clutches} clutch states to classify",
               "give fewer clutches (the bundled presets have at most 4)", limit)


def dp_memory_bytes(n_steps: int, n_rows: int, n_modes: int, n_columns: int = 0, pad_rows: float = 0) -> int:
    """Estimated memory of a DP's dominant arrays [bytes] (float64).

    ``8 [(n + 1)((R + 1) M + R) + 14 n W + 4 R W + M (R + 2 P + 3)]``: the
    cost-to-go and the SoC grids of every step; the per-step candidate arrays
    (fuel, power, speeds, costs, SoC changes, ...; about 14 per candidate);
    one step's rows x candidates totals; one step's padded cost-to-go row,
    whose padding is the largest SoC change of a step in grid spacings.

    Parameters
    ----------
    n_steps : int
        Steps n of the cycle (times its repetitions).
    n_rows : int
        SoC grid points R per step (at most the grid's ``max_soc_rows`` plus the top row).
    n_modes : int
        Operating modes M.
    n_columns : int
        Candidate columns W per step, all modes side by side (0: not known yet).
    pad_rows : float
        Largest SoC change of one step in grid spacings P (energy-counting battery; 0 otherwise).

    Returns
    -------
    int
    """
    n, r, m, w = int(n_steps), int(n_rows), int(n_modes), int(n_columns)
    floats = (n + 1) * ((r + 1) * m + r) + 14 * n * w + 4 * r * w + m * (r + 2 * float(pad_rows) + 3)
    return int(8 * floats)


def simulation_steps(duration_s: float, dt_s: float, repeat: int = 1) -> int:
    """Steps of a simulation: ``duration / dt x repeat``.

    Parameters
    ----------
    duration_s : float [s]
        Duration of the cycle.
    dt_s : float [s]
        Integration step.
    repeat : int
        Repetitions of the cycle.

    Returns
    -------
    int
    """
    return int(round(float(duration_s) / float(dt_s))) * int(repeat)


def simulation_memory_bytes(n_steps: int) -> int:
    """Estimated memory of a simulation's records [bytes]: ``steps x`` :data:`SIM_STEP_BYTES`.

    Parameters
    ----------
    n_steps : int

    Returns
    -------
    int
    """
    return int(n_steps) * SIM_STEP_BYTES


def check_simulation_size(duration_s: float, dt_s: float, repeat: int = 1) -> None:
    """Refuse a simulation above the ``sim_steps`` or the ``memory_gib`` limit, before anything is allocated.

    Parameters
    ----------
    duration_s : float [s]
    dt_s : float [s]
    repeat : int

    Raises
    ------
    RequestTooLargeError
    """
    steps = simulation_steps(duration_s, dt_s, repeat)
    what = f"simulating {float(duration_s) * int(repeat):g} s at dt {float(dt_s):g} s (duration / dt)"
    check_size("sim_steps", steps, what, "raise --dt")
    check_size("memory_gib", simulation_memory_bytes(steps) / GIB,
               f"{what}: the records of {steps:,} steps ({SIM_STEP_BYTES} bytes each)", "raise --dt")

#: Memory of one design of a screened space in the main process [bytes]: its record and its share of the classes
#: and keys (measured on 2 PGs with one link, 95 040 designs in 58 712 classes: 469 B; fewer on spaces with
#: fewer classes per design, such as 3 PGs; rounded up to leave room for the per-class arrays of the bounds).
SCREEN_DESIGN_BYTES = 600


def screen_space_memory_bytes(n_designs: int) -> int:
    """Estimated memory of a screened design space [bytes]: ``designs x`` :data:`SCREEN_DESIGN_BYTES`.

    Parameters
    ----------
    n_designs : int
        Designs of the space (its clutch sets, before a ``reach`` filter).

    Returns
    -------
    int
    """
    return int(n_designs) * SCREEN_DESIGN_BYTES


def check_screen_space_size(n_designs: int, what: str) -> None:
    """Refuse a screening whose design space would need more memory than the ``memory_gib`` limit.

    Parameters
    ----------
    n_designs : int
    what : str
        The space, for the message (``"2 PGs, 1 link, at most 4 clutches: 1,080 layouts"``).

    Raises
    ------
    RequestTooLargeError
    """
    check_size("memory_gib", screen_space_memory_bytes(n_designs) / GIB,
               f"screening {what}: {int(n_designs):,} designs of about {SCREEN_DESIGN_BYTES} bytes each",
               "give fewer --clutches")


#: Memory of the summaries of one distinct mode per cycle step in the main process [bytes]: the stacked table
#: (79 B: the Lagrangian minima at 8 multipliers 64 B, largest charge 8 B, smallest speeds 6 B, feasibility 1 B)
#: and the per-mode summaries it is stacked from (measured: the 96 264 distinct modes of part 1 of 20 of the 3-PG
#: two-link space on US06's 600 steps, 11.8 GB peak with its 3.3 M designs: about 165 B; rounded up).
SCREEN_MODE_STEP_BYTES = 170


def check_screen_modes_size(n_designs: int, n_modes: int, n_steps: int, what: str) -> None:
    """Refuse a screening whose design space and mode summaries would need more memory than the ``memory_gib`` limit.

    Known after the key phase (the distinct modes), before the mode phase allocates their summaries.

    Parameters
    ----------
    n_designs : int
    n_modes : int
        Distinct operating modes of the space.
    n_steps : int
        Steps of every screened cycle together.
    what : str
        The space, for the message.

    Raises
    ------
    RequestTooLargeError
    """
    estimate = screen_space_memory_bytes(n_designs) + int(n_modes) * int(n_steps) * SCREEN_MODE_STEP_BYTES
    check_size("memory_gib", estimate / GIB,
               f"screening {what}: {int(n_designs):,} designs and the summaries of {int(n_modes):,} distinct modes "
               f"over {int(n_steps):,} cycle steps (about {SCREEN_MODE_STEP_BYTES} bytes a mode and step)",
               "screen the space in more parts (--part I/N)")


#: PG counts the exhaustive enumeration supports.
SUPPORTED_PGS = (1, 2, 3)
#: Memory of one reachable state in a worker's state table [bytes] (measured on 3 PGs, rounded up).
_STATE_BYTES = 200


def _bell(n: int) -> int:
    """Number of partitions of an n-set (Bell number)."""
    row = [1]
    for _ in range(n):
        nxt = [row[-1]]
        for v in row:
            nxt.append(nxt[-1] + v)
        row = nxt
    return row[0]


def estimated_states_per_layout(n_pgs: int, links: int = 0) -> int:
    """Upper bound on the clutch states of one layout: partitions of its shafts and ground.

    Parameters
    ----------
    n_pgs : int
        Number of planetary gears.
    links : int
        Permanent links (each removes one shaft).

    Returns
    -------
    int
    """
    return _bell(3 * n_pgs - links + 1)


def check_request_size(n_pgs: int, links: int | None) -> None:
    """Refuse, before any work, PG counts outside 1-3 (the state table alone would not fit in memory).

    Parameters
    ----------
    n_pgs : int
        Number of planetary gears asked for.
    links : int
        Permanent links asked for.

    Raises
    ------
    EnumerationError
        Naming the supported range and, above it, the estimated states and memory per worker.
    """
    if isinstance(n_pgs, bool) or not isinstance(n_pgs, int):
        raise EnumerationError(f"--pgs must be an integer (1, 2 or 3), got {n_pgs!r}")
    if n_pgs < 1:
        raise EnumerationError(f"--pgs must be a positive integer (1, 2 or 3), got {n_pgs}")
    if n_pgs not in SUPPORTED_PGS:
        detail = ""
        if n_pgs > SUPPORTED_PGS[-1]:
            states = estimated_states_per_layout(n_pgs)
            detail = (f": {n_pgs} PGs have up to {states:,} clutch states per layout, about "
                      f"{states * _STATE_BYTES / 1e9:.1f} GB per worker before any result")
        raise EnumerationError(f"--pgs must be 1, 2 or 3, got {n_pgs}{detail}")
    if isinstance(links, int) and not isinstance(links, bool) and links > 2 * (n_pgs - 1):
        # Said before the shaft count, which would be negative and meaningless.
        if n_pgs == 1:
            raise EnumerationError(f"permanent links join two PGs: --links needs --pgs 2 or more (got --links {links})")
        raise EnumerationError(
            f"--links {links}: at most {2 * (n_pgs - 1)} permanent links keep every PG free for {n_pgs} PGs"
        )
