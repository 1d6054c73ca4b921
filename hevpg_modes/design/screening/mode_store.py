"""A persistent cache of the per-mode summaries, shared by every screening run on this machine.

A mode's :class:`~hevpg_modes.design.screening.modes_cache.ModeSummary` on a
cycle depends only on the mode's kinematics (its
:func:`~hevpg_modes.design.screening.modes_cache.relation_key`), the cycle's
demand, the components, the control grid, the final-SoC condition (through
the multipliers of the bound) and the format of a summary.  The store keeps
them under one folder per **context** (every input but the mode: a hash of
the cycle's time, speed and grade, the step demand the powertrain makes of
it, the powertrain's parameters and maps, the grid, the multipliers and
:data:`SUMMARY_FORMAT`), one file per saved chunk of modes, each named by the
hash of its modes, written atomically
(:func:`~hevpg_modes.base.run_control.atomic_write`).  So two processes that
write at once each write whole files of their own (or the same file with the
same content); a file that cannot be read (cut short, corrupted, of another
format) is skipped with a warning and its modes are computed again.  A
second screening of an overlapping space, with another ``--top``, other
weights or after an interrupt, computes only the modes the store lacks.

Where it lives: ``$HEVPG_CACHE_DIR/modes`` when ``HEVPG_CACHE_DIR`` is set,
otherwise ``$XDG_CACHE_HOME/hevpg_modes/modes`` (``~/.cache/hevpg_modes/modes``);
``hevpg screen --mode-cache DIR`` puts it elsewhere, ``--mode-cache off``
turns it off, ``--clear-mode-cache`` empties it (docs/screening.md, "Mode cache").
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.util
import os
import pickle
import shutil
import warnings
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import sympy

from hevpg_modes.base.run_control import atomic_write
from hevpg_modes.design.screening.modes_cache import ModeSummary, summarise_modes, summary_inputs
from hevpg_modes.energy.operating_modes import OperatingMode

if TYPE_CHECKING:  # the types only
    from hevpg_modes.components.params import Powertrain
    from hevpg_modes.cycles.drive_cycle import DriveCycle
    from hevpg_modes.energy.control_grid import ControlGrid
    from hevpg_modes.energy.operating_modes import StepDemand

__all__ = ["SUMMARY_FORMAT", "KEY_FORMAT", "CACHE_ENV", "ModeStore", "KeyStore", "default_cache_dir", "clear_mode_cache",
           "resolve_mode_cache", "open_mode_store", "summarise_and_store"]

#: Version of what a stored summary holds and how it is computed; a change of either bumps it
#: (the old files are then never read: they are in another context folder).
SUMMARY_FORMAT = 2
#: Version of what a stored key's modes hold; the context also hashes the code that computes them (:class:`KeyStore`).
KEY_FORMAT = 1
#: The modules whose code makes a key's modes: a change in any of them starts a new key context.
_KEY_CODE_MODULES = ("hevpg_modes.gears.classify", "hevpg_modes.gears.state_keys", "hevpg_modes.gears.exact_linalg",
                     "hevpg_modes.gears.mode_types", "hevpg_modes.energy.operating_modes",
                     "hevpg_modes.design.screening.modes_cache")
#: Environment variable naming the cache root (the store is its ``modes`` folder).
CACHE_ENV = "HEVPG_CACHE_DIR"
_SUFFIX = ".pkl"


def default_cache_dir() -> Path:
    """Folder of the mode cache: ``$HEVPG_CACHE_DIR/modes``, else ``$XDG_CACHE_HOME/hevpg_modes/modes``.

    ``XDG_CACHE_HOME`` defaults to ``~/.cache``.

    Returns
    -------
    Path
    """
    root = os.environ.get(CACHE_ENV)
    if root:
        return Path(root).expanduser() / "modes"
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg).expanduser() / "hevpg_modes" / "modes"


def resolve_mode_cache(setting: str | os.PathLike[str] | None) -> Path | None:
    """The cache folder a ``--mode-cache`` value names.

    Parameters
    ----------
    setting : str, path-like or None
        ``"off"`` or None: no cache; ``"on"`` or ``"default"``:
        :func:`default_cache_dir`; anything else: that folder.

    Returns
    -------
    Path or None
    """
    if setting is None or str(setting) == "off":
        return None
    if str(setting) in ("on", "default"):
        return default_cache_dir()
    return Path(setting).expanduser()


def clear_mode_cache(root: str | os.PathLike[str] | None = None) -> int:
    """Delete every stored summary and key's modes under ``root`` (default: :func:`default_cache_dir`).

    Only the context folders the stores write (``ctx-*``, ``keys-*``) are
    removed, so a wrongly given folder loses nothing else.

    Parameters
    ----------
    root : str or path-like, optional

    Returns
    -------
    int
        Number of files removed.
    """
    base = default_cache_dir() if root is None else Path(root)
    n = 0
    if base.is_dir():
        for ctx in [*base.glob("ctx-*"), *base.glob("keys-*")]:
            if ctx.is_dir():
                n += sum(1 for _ in ctx.glob(f"*{_SUFFIX}"))
                shutil.rmtree(ctx, ignore_errors=True)
    return n


def _fingerprint(obj, out: list) -> None:
    """Append a canonical text of ``obj`` (dataclasses, arrays, containers, scalars) to ``out``."""
    if isinstance(obj, np.ndarray):
        a = np.ascontiguousarray(obj)
        out.append(f"nd{a.dtype.str}{a.shape}:{hashlib.sha256(a.tobytes()).hexdigest()}")
    elif isinstance(obj, (bool, int, float, complex, str, bytes, type(None), np.generic)):
        out.append(f"{type(obj).__name__}:{obj!r}")
    elif isinstance(obj, Mapping):
        out.append("{")
        for k in sorted(obj, key=repr):
            out.append(repr(k))
            _fingerprint(obj[k], out)
        out.append("}")
    elif isinstance(obj, (list, tuple)):
        out.append("[")
        for x in obj:
            _fingerprint(x, out)
        out.append("]")
    elif dataclasses.is_dataclass(obj) or hasattr(obj, "__dict__"):
        # Every attribute (a dataclass's fields and anything it derived in __post_init__), by name.
        out.append(type(obj).__module__ + "." + type(obj).__qualname__ + "(")
        _fingerprint({k: v for k, v in vars(obj).items() if k != "source"}, out)
        out.append(")")
    else:
        out.append(repr(obj))


def _digest(parts: Iterable) -> str:
    text: list = []
    for p in parts:
        _fingerprint(p, text)
    return hashlib.sha256("\x1f".join(text).encode()).hexdigest()


def _mode_id(relation_key: str) -> str:
    return hashlib.sha256(relation_key.encode()).hexdigest()[:32]


def _pack(s: ModeSummary) -> tuple:
    return (s.feasible, s.lagrangian, s.max_charge, s.min_speed, s.reference_ratio)


def _valid(rec, n: int, n_mu: int) -> bool:
    """A stored record of the right shape for this context (so a foreign or damaged one is not used)."""
    if not (isinstance(rec, tuple) and len(rec) == 5):
        return False
    feasible, lagrangian, max_charge, min_speed, ratio = rec
    ok = (isinstance(feasible, np.ndarray) and feasible.shape == (n,) and feasible.dtype == bool
          and isinstance(lagrangian, np.ndarray) and lagrangian.shape == (n_mu, n)
          and isinstance(max_charge, np.ndarray) and max_charge.shape == (n,))
    ok = ok and (min_speed is None or (isinstance(min_speed, np.ndarray) and min_speed.shape == (3, n)))
    return ok and (ratio is None or (isinstance(ratio, np.ndarray) and ratio.shape == (3,)))


def _read_pickle(path: Path, fmt: int, what: str) -> dict:
    """A cache file's dict of format ``fmt`` (``{}`` with a warning when it cannot be read: what it held is
    computed again); ``what`` names the kind of file in the warning."""
    try:
        with open(path, "rb") as fh:
            data = pickle.load(fh)
        if not (isinstance(data, dict) and data.get("format") == fmt):
            raise ValueError(f"not a {what} file of this format")
        return data
    except Exception as exc:  # noqa: BLE001 - any unreadable file is skipped, its contents recomputed
        warnings.warn(f"mode cache: ignoring unreadable {path} ({type(exc).__name__}: {exc}); its modes are "
                      "computed again", RuntimeWarning, stacklevel=4)
        return {}


def _file_name(sorted_ids: Iterable[str]) -> str:
    """A cache file's name: the hash of the ids it holds, in order (the same file only with the same contents)."""
    return hashlib.sha256("".join(sorted_ids).encode()).hexdigest()[:24] + _SUFFIX


def _write_pickle(path: Path, data: dict) -> None:
    """Write a cache file atomically (its folder made first); an OSError is the caller's to report."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path, "wb") as fh:
        pickle.dump(data, fh, protocol=pickle.HIGHEST_PROTOCOL)


class ModeStore:
    """The stored summaries of one set of cycles, one powertrain, one grid and one set of multipliers.

    Parameters
    ----------
    root : str or path-like
        The cache folder (:func:`default_cache_dir`, or ``--mode-cache DIR``).
    cycles : sequence of DriveCycle
    demands : sequence of StepDemand
        The step demand of each cycle with ``powertrain``.
    grid : ControlGrid
    mus : numpy.ndarray
        Multipliers of the bound [g per unit SoC].
    powertrain : Powertrain

    Attributes
    ----------
    dirs : list of Path
        One context folder per cycle.
    evaluated : int
        Modes this process computed and saved through the store (a test of a warm run reads 0).
    """

    def __init__(self, root: str | os.PathLike[str], cycles: Sequence[DriveCycle], demands: Sequence[StepDemand],
                 grid: ControlGrid, mus: np.ndarray, powertrain: Powertrain) -> None:
        self.root = Path(root)
        common = ("hevpg-mode-summary", SUMMARY_FORMAT, grid, np.asarray(mus, dtype=float), powertrain)
        self.dirs = []
        self.shapes = []
        for c, d in zip(cycles, demands):
            ctx = _digest(common + (c.time_s, c.speed_m_s, getattr(c, "grade_rad", None),
                                    d.output_speed_rad_s, d.output_torque_demand_nm, float(d.dt_s)))
            self.dirs.append(self.root / f"ctx-{ctx[:24]}")
            self.shapes.append((int(d.output_speed_rad_s.size), int(len(mus))))
        self.evaluated = 0

    def _read(self, path: Path) -> dict:
        modes = _read_pickle(path, SUMMARY_FORMAT, "mode-summary").get("modes")
        return modes if isinstance(modes, dict) else {}

    def load(self, relation_keys: Iterable[str]) -> dict[str, list[ModeSummary]]:
        """The stored summaries (one per cycle) of those of ``relation_keys`` the store has on every cycle.

        Parameters
        ----------
        relation_keys : iterable of str

        Returns
        -------
        dict
            Relation key -> list of ModeSummary (one per cycle).
        """
        wanted = {_mode_id(rk): rk for rk in relation_keys}
        per_cycle: list[dict] = []
        for d, (n, n_mu) in zip(self.dirs, self.shapes):
            found: dict = {}
            if d.is_dir():
                for path in sorted(d.glob(f"*{_SUFFIX}")):
                    for mid, rec in self._read(path).items():
                        if mid in wanted and mid not in found and _valid(rec, n, n_mu):
                            found[mid] = rec
            per_cycle.append(found)
        out = {}
        for mid, rk in wanted.items():
            if all(mid in f for f in per_cycle):
                out[rk] = [ModeSummary(*f[mid]) for f in per_cycle]
        return out

    def save(self, summaries: Mapping[str, Sequence[ModeSummary]]) -> None:
        """Store newly computed summaries (one file per cycle for this chunk of modes, written atomically).

        Parameters
        ----------
        summaries : mapping
            Relation key -> list of ModeSummary (one per cycle).
        """
        if not summaries:
            return
        ids = sorted((_mode_id(rk), rk) for rk in summaries)
        name = _file_name(mid for mid, _ in ids)
        for j, d in enumerate(self.dirs):
            _write_pickle(d / name, {"format": SUMMARY_FORMAT,
                                     "modes": {mid: _pack(summaries[rk][j]) for mid, rk in ids}})
        self.evaluated += len(summaries)



def open_mode_store(setting: str | os.PathLike[str] | None, cycles: Sequence[DriveCycle], grid_name: str | ControlGrid,
                    soc_final: str, powertrain: Powertrain) -> ModeStore | None:
    """The store of a run's summaries, or None when the cache is off.

    Parameters
    ----------
    setting : str, path-like or None
        As :func:`resolve_mode_cache` (``"off"``/None, ``"on"``, a folder).
    cycles : sequence of DriveCycle
    grid_name : str or ControlGrid
    soc_final : {"sustain", "free"}
    powertrain : Powertrain

    Returns
    -------
    ModeStore or None
    """
    root = resolve_mode_cache(setting)
    if root is None:
        return None
    pt, grid, mus, demands = summary_inputs(cycles, grid_name, soc_final, powertrain)
    return ModeStore(root, cycles, demands, grid, mus, pt)


def summarise_and_store(modes: Sequence[OperatingMode], relation_keys: Sequence[str], cycles: Sequence[DriveCycle],
                        grid_name: str | ControlGrid, soc_final: str, powertrain: Powertrain | None,
                        store: ModeStore | None) -> list[list[ModeSummary]]:
    """Worker task: :func:`~hevpg_modes.design.screening.modes_cache.summarise_modes`, saved to ``store`` as it ends.

    Saved by the worker, so the chunks finished before an interrupt are kept.

    Parameters
    ----------
    modes : sequence of OperatingMode
    relation_keys : sequence of str
        The relation key of each mode.
    cycles : sequence of DriveCycle
    grid_name : str or ControlGrid
    soc_final : {"sustain", "free"}
    powertrain : Powertrain or None
    store : ModeStore or None
        None: compute only.

    Returns
    -------
    list of list of ModeSummary
        Per mode, one summary per cycle.
    """
    out = summarise_modes(modes, cycles, grid_name, soc_final, powertrain)
    if store is not None:
        try:
            store.save(dict(zip(relation_keys, out)))
        except OSError as exc:  # a full or read-only cache costs a recomputation later, never the run
            warnings.warn(f"mode cache: could not write to {store.root} ({exc})", RuntimeWarning, stacklevel=2)
    return out


def _code_digest(modules: Sequence[str]) -> str:
    """A hash of the source files of ``modules`` (and the sympy version, whose printing makes the relation keys)."""
    h = hashlib.sha256(f"sympy {sympy.__version__}".encode())
    for name in modules:
        spec = importlib.util.find_spec(name)
        origin = spec.origin if spec is not None else None
        h.update(name.encode() + (Path(origin).read_bytes() if origin else b"?"))
    return h.hexdigest()


def _key_id(key: tuple) -> str:
    return hashlib.sha256(repr(key).encode()).hexdigest()[:32]


def _valid_rows(rows, modes: Mapping) -> bool:
    """A stored key's rows: ``(relation key, engine_on, mode_type)`` each, with its mode in the file."""
    return isinstance(rows, list) and all(
        isinstance(r, tuple) and len(r) == 3 and isinstance(r[0], str) and isinstance(r[1], bool)
        and (r[2] is None or isinstance(r[2], int)) and isinstance(modes.get(r[0]), OperatingMode) for r in rows)


class KeyStore:
    """The stored operating modes of column-space keys (the screening's exact-algebra phase), beside the summaries.

    A key's modes depend only on the key, the component inertias and the
    largest number of free speeds, and on the code that derives them: the
    context folder (``keys-*`` in the mode cache's folder) hashes all of
    these, the source of :data:`_KEY_CODE_MODULES` and the sympy version
    included, so a change of any of them is never served stale modes.

    Parameters
    ----------
    root : str or path-like
        The mode cache's folder (:attr:`ModeStore.root`).
    inertias : tuple of Fraction
        Component inertias [kg m^2] of the enumeration.
    max_dof : int

    Attributes
    ----------
    dir : Path
        The context folder.
    computed : int
        Keys this process computed and saved through the store.
    """

    def __init__(self, root: str | os.PathLike[str], inertias: Sequence, max_dof: int) -> None:
        ctx = _digest(("hevpg-key-modes", KEY_FORMAT, _code_digest(_KEY_CODE_MODULES), tuple(map(str, inertias)),
                       int(max_dof)))
        self.dir = Path(root) / f"keys-{ctx[:24]}"
        self.computed = 0

    def load(self, keys: Iterable[tuple]) -> dict[tuple, tuple[list, dict[str, OperatingMode]]]:
        """The stored modes of those of ``keys`` the store has.

        Parameters
        ----------
        keys : iterable of tuple
            Column-space keys.

        Returns
        -------
        dict
            Key -> (its ``(relation key, engine_on, mode_type)`` rows, relation key -> mode).
        """
        wanted = {_key_id(k): k for k in keys}
        out: dict = {}
        if not self.dir.is_dir():
            return out
        for path in sorted(self.dir.glob(f"*{_SUFFIX}")):
            data = _read_pickle(path, KEY_FORMAT, "key")
            stored = data.get("modes")
            modes: dict = stored if isinstance(stored, dict) else {}
            for kid, rec in (data.get("keys") or {}).items():
                key = wanted.get(kid)
                if key is None or key in out or not (isinstance(rec, tuple) and len(rec) == 2 and rec[0] == key):
                    continue
                if _valid_rows(rec[1], modes):
                    out[key] = (rec[1], {rk: modes[rk] for rk, _, _ in rec[1]})
        return out

    def save(self, keys: Sequence[tuple], rows: Sequence[list], modes: Mapping[str, OperatingMode]) -> None:
        """Store newly computed keys' modes (one file, written atomically; a failed write only warns).

        Parameters
        ----------
        keys : sequence of tuple
        rows : sequence of list
            Per key, its ``(relation key, engine_on, mode_type)`` rows.
        modes : mapping
            Relation key -> mode (without exact matrices), for every relation key in ``rows``.
        """
        if not keys:
            return
        ids = [_key_id(k) for k in keys]
        name = _file_name(sorted(ids))
        data = {"format": KEY_FORMAT, "keys": {kid: (k, list(r)) for kid, k, r in zip(ids, keys, rows)},
                "modes": {rk: modes[rk] for r in rows for rk, _, _ in r}}
        try:
            _write_pickle(self.dir / name, data)
        except OSError as exc:  # a full or read-only cache costs a recomputation later, never the run
            warnings.warn(f"mode cache: could not write to {self.dir} ({exc})", RuntimeWarning, stacklevel=2)
            return
        self.computed += len(keys)
