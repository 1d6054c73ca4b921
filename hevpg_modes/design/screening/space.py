"""The screened design space: layouts x clutch sets (at most K), their useful states and design classes.

A **design** is an enumerated layout (:mod:`hevpg_modes.layouts.layout`) plus a set
of at most ``K`` of its clutch candidates (with ``disconnects``, also the
disconnect clutches of :func:`~hevpg_modes.layouts.layout.disconnect_candidates`).
Its states are the closed partitions of every subset of its clutches; each
is classified from the column space of its component speed rows
(:func:`~hevpg_modes.gears.state_keys.column_space_key`, exactly as the
enumeration and ``classify_topology`` do).  The operating modes of a design
are a function of the set of column-space keys of its useful states, so
designs with the same key set form one **design class** (identical DP).

A gear is **idle** in a design when dropping its Willis constraint leaves the
component kinematics of every useful state unchanged: the design is then
really one with fewer gears.

The types (:class:`ScreenSpec`, :class:`DesignRecord`, :class:`DesignClass`,
:class:`DesignSpace`, the disconnect clutches) are defined in
:mod:`hevpg_modes.design.screening.designs` and exported here too.  The
build goes chunk by chunk of layouts (:func:`build_space`), on an executor
when one is given, with checkpoints.
"""

from __future__ import annotations

import gc
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import Executor
from contextlib import contextmanager
from dataclasses import dataclass
from functools import lru_cache
from itertools import combinations
from math import comb

from hevpg_modes.design.screening.designs import (
    RATIO_ORDERS,
    DesignClass,
    DesignRecord,
    DesignSpace,
    ScreenSpec,
    disconnect_candidates,
    disconnect_shafts,
    element_name,
    space_part,
)
from hevpg_modes.errors import EnumerationError
from hevpg_modes.gears.exact_linalg import nullspace
from hevpg_modes.gears.mode_types import USEFUL
from hevpg_modes.gears.state_keys import classify_key, column_space_key, component_inertias
from hevpg_modes.layouts.enumeration import make_spec
from hevpg_modes.layouts.filters import parse_requirements
from hevpg_modes.layouts.identity import gear_orders
from hevpg_modes.layouts.layout import Layout, clutch_candidates, join, unique_layouts

#: Layouts per task (and per resume file) of the design-space build: a few seconds of work for 2 PGs.
LAYOUT_CHUNK = 16

__all__ = ["disconnect_shafts", "disconnect_candidates", "element_name", "ScreenSpec", "make_screen_spec", "space_part",
           "DesignRecord", "DesignClass", "DesignSpace", "build_space", "space_layouts",
           "RATIO_ORDERS", "LAYOUT_CHUNK", "space_chunks", "design_count", "SpacePart", "chunk_designs", "SpaceMerger",
           "SpaceCheckpoint", "paused_gc"]


def make_screen_spec(n_pgs: int, *, mg2_on_output: bool = False, either_mg_on_output: bool = False, links: int = 0,
                     ratio: str | float | Sequence[float] | None = None, max_clutches: int = 3, disconnects: bool = False,
                     reach: str | Iterable | None = None, layouts: Sequence[int] = (), ratio_orders: str = "canonical") -> ScreenSpec:
    """Build a :class:`ScreenSpec` from CLI-style options.

    Parameters
    ----------
    n_pgs : int
    mg2_on_output, either_mg_on_output : bool
        Component placement (see :func:`~hevpg_modes.layouts.enumeration.make_spec`).
    links : int
        Permanent links between PGs.
    ratio : str, float or sequence, optional
        Ring-to-sun ratios [-] (default 2.6, 2.63, 2.7).
    max_clutches : int
        At most this many clutches per design.
    disconnects : bool
        Offer disconnect clutches.
    reach : str or iterable, optional
        Mode types every design must reach (:func:`~hevpg_modes.layouts.filters.parse_requirements`).
    layouts : sequence of int
        Restrict to these layout positions (tests, benchmarks).
    ratio_orders : {"canonical", "all"}
        See :class:`ScreenSpec`.

    Returns
    -------
    ScreenSpec
    """
    if isinstance(max_clutches, bool) or not isinstance(max_clutches, int) or max_clutches < 0:
        raise EnumerationError(f"--clutches must be a non-negative integer, got {max_clutches!r}")
    spec = make_spec(n_pgs, mg2_on_output, either_mg_on_output, links, ratio)
    req = parse_requirements(reach) if reach else ()
    return ScreenSpec(spec, max_clutches, bool(disconnects), req, tuple(int(i) for i in layouts), ratio_orders)


@contextmanager
def paused_gc() -> Iterator[None]:
    """The cyclic garbage collector off for the block (restored after it).

    Building, unpickling and merging a space allocate millions of small
    tuples that are never garbage; each collection then walks the whole
    heap, and on a 2-PG space the collections took about three quarters of
    the main process's time of unpickling and merging the chunks.  The
    structures are acyclic, so nothing is lost: what a block leaves the
    collector finds after it.

    Yields
    ------
    None
    """
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


@lru_cache(maxsize=200_000)
def _element_rows(labels: tuple, ratios: tuple, n_pgs: int, drop: int) -> tuple:
    """Speed row of every partition element except ground; gear ``drop`` (>= 0) without its Willis row."""
    ground = labels[3 * n_pgs]
    n_el = len(labels)
    blocks = sorted({labels[i] for i in range(n_el) if labels[i] != ground})
    index = {b: i for i, b in enumerate(blocks)}
    constraints = []
    for p, (R, S) in enumerate(ratios):
        if p == drop:
            continue
        row = [0] * len(blocks)
        for node, coeff in ((3 * p, S), (3 * p + 1, R), (3 * p + 2, -(R + S))):
            if labels[node] != ground:
                row[index[labels[node]]] += coeff
        if any(row):
            constraints.append(row)
    basis = nullspace(constraints, len(blocks)) if blocks else []
    zero = (0,) * len(basis)
    return tuple(zero if labels[i] == ground else tuple(v[index[labels[i]]] for v in basis) for i in range(n_el))


class _LayoutStates:
    """Partitions of the clutch subsets of one layout and the classification of their states."""

    def __init__(self, spec: ScreenSpec, layout: Layout):
        self.spec, self.layout = spec, layout
        n = layout.n_pgs
        self.n = n
        cands = list(clutch_candidates(layout))
        self.n_plain = len(cands)
        if spec.disconnects:
            cands += list(disconnect_candidates(layout))
        self.cands = tuple(cands)
        shafts = disconnect_shafts(layout) if spec.disconnects else ()
        self.shaft_of = {home: 3 * n + 1 + j for j, (home, _) in enumerate(shafts)}
        base = layout.base_labels() + tuple(range(3 * n + 1, 3 * n + 1 + len(shafts)))
        self.part = {(): base}
        self.inertias = component_inertias(spec.enumeration.final_drive)
        self.key_of: dict = {}
        self.dropped_key: dict = {}  # (labels, comps, gear) -> column key of the state without that gear

    def partition(self, subset: tuple) -> tuple:
        p = self.part.get(subset)
        if p is None:
            a, b = self.cands[subset[-1]]
            p = self.part[subset] = join(self.partition(subset[:-1]), a, b, self.n)
        return p

    def state(self, labels: tuple, comps: tuple):
        """(column key or None when not useful, KeyClass) of one state."""
        hit = self.key_of.get((labels, comps))
        if hit is None:
            rows = _element_rows(labels, self.spec.enumeration.ratios, self.n, -1)
            K = tuple(rows[c] for c in comps)
            if not any(K[0]):
                hit = (None, None)
            else:
                key = column_space_key(K)
                kc = classify_key(key, self.inertias, self.spec.enumeration.max_dof)
                hit = (key if kc.status == USEFUL else None, kc)
            self.key_of[(labels, comps)] = hit
        return hit

    def gear_idle(self, p: int, useful: list) -> bool:
        """Gear ``p`` changes the component kinematics of none of the useful states."""
        for labels, comps, key in useful:
            # The designs of a layout share most of their states: each state's key without gear p is found once.
            dropped = self.dropped_key.get((labels, comps, p))
            if dropped is None:
                rows = _element_rows(labels, self.spec.enumeration.ratios, self.n, p)
                dropped = self.dropped_key[(labels, comps, p)] = column_space_key(tuple(rows[c] for c in comps))
            if dropped != key:
                return False
        return True


def _design_subsets(ls: _LayoutStates, max_clutches: int):
    """Clutch subsets that are designs (a home brake only with its disconnect)."""
    n_c = len(ls.cands)
    home_brake = n_c - 1 if ls.spec.disconnects else None
    for size in range(max_clutches + 1):
        for subset in combinations(range(n_c), size):
            if home_brake is not None and home_brake in subset and ls.n_plain not in subset:
                continue  # brakes the output while it is on its node: holds the vehicle
            yield subset


def _layout_designs(ls: _LayoutStates, classes: dict, empty: list) -> int:
    """Add the designs of one layout to ``classes`` (key tuple -> DesignClass); returns their count."""
    spec = ls.spec
    layout = ls.layout
    count = 0
    for subset in _design_subsets(ls, spec.max_clutches):
        clutches = tuple(ls.cands[i] for i in subset)
        detached = tuple(sorted(a for a, b in clutches if b > 3 * ls.n))
        comps = tuple(ls.shaft_of[c] if c in detached else c for c in layout.components)
        useful, types = [], set()
        keys = set()
        for r in range(len(subset) + 1):
            for sub in combinations(subset, r):
                labels = ls.partition(sub)
                key, kc = ls.state(labels, comps)
                if key is None or key in keys:
                    continue
                keys.add(key)
                useful.append((labels, comps, key))
                if kc.mode_type is not None:
                    types.add(kc.mode_type)
                if kc.engine_off_type is not None:
                    types.add(kc.engine_off_type)
        if spec.reach and not all(req & types for req in spec.reach):
            continue
        count += 1
        idle = sum(ls.gear_idle(p, useful) for p in range(ls.n)) if useful else 0
        rec = DesignRecord(layout, clutches, detached, idle)
        if not keys:
            empty.append(rec)
            continue
        ktuple = tuple(sorted(keys))
        cls = classes.get(ktuple)
        if cls is None:
            cls = classes[ktuple] = DesignClass(ktuple, [], frozenset(types))
        cls.members.append(rec)
    return count


def space_layouts(spec: ScreenSpec) -> list:
    """The layouts of the space: the unique layouts (or ``spec.layouts`` of them), each in every gear order
    with ``ratio_orders="all"`` and unequal ratios.

    Parameters
    ----------
    spec : ScreenSpec

    Returns
    -------
    list of Layout
    """
    e = spec.enumeration
    layouts = unique_layouts(e.n_pgs, e.share, e.links)
    if spec.layouts:
        layouts = [layouts[i] for i in spec.layouts]
    if spec.ratio_orders == "all" and len(set(e.ratios)) > 1:
        layouts = [image for layout in layouts for image in gear_orders(layout)]
    return layouts


def space_chunks(layouts: Sequence[Layout], chunk: int = LAYOUT_CHUNK) -> list[list[Layout]]:
    """The layouts in consecutive chunks of ``chunk``: one build task (and one resume file) each.

    Parameters
    ----------
    layouts : list of Layout
        :func:`space_layouts`.
    chunk : int
        Layouts per chunk (fixed, so that a resumed build finds its chunks whatever the workers).

    Returns
    -------
    list of list of Layout
    """
    return [list(layouts[i:i + chunk]) for i in range(0, len(layouts), chunk)]


def design_count(spec: ScreenSpec, layouts: Sequence[Layout]) -> int:
    """Designs of ``layouts`` before the ``reach`` filter (the clutch sets, counted without classifying them).

    Parameters
    ----------
    spec : ScreenSpec
    layouts : list of Layout

    Returns
    -------
    int
        With ``spec.reach`` the space has at most this many designs.
    """
    total = 0
    k = spec.max_clutches
    for layout in layouts:
        n_c = len(clutch_candidates(layout))
        if not spec.disconnects:
            total += sum(comb(n_c, j) for j in range(k + 1))
            continue
        n_d = len(disconnect_candidates(layout))
        # a home brake only with the output's disconnect clutch: all subsets without it, plus those with both
        without = sum(comb(n_c + n_d - 1, j) for j in range(k + 1))
        both = sum(comb(n_c + n_d - 2, j) for j in range(k - 1)) if k >= 2 else 0
        total += without + both
    return total


@dataclass
class SpacePart:
    """The designs of one chunk of layouts, compact (what one build task returns; picklable and small).

    Keys and layouts are sent once per chunk and named by their position,
    so that neither the pickling nor the merge hashes a key once per class.

    Attributes
    ----------
    n_designs : int
    layouts : list of Layout
        The chunk's layouts.
    keys : list
        The chunk's distinct column-space keys.
    classes : list of (tuple of int, frozenset, list)
        Per class, in order of first appearance: positions of its sorted keys
        in :attr:`keys`, its mode types, and its members in layout and
        clutch-set order, each ``(layout position, clutches, detached, idle gears)``.
    empty : list of tuple
        Designs without a useful state, as the members.
    """

    n_designs: int
    layouts: list[Layout]
    keys: list
    classes: list[tuple[tuple[int, ...], frozenset, list[tuple]]]
    empty: list[tuple]


def chunk_designs(spec: ScreenSpec, layouts: Sequence[Layout]) -> SpacePart:
    """The designs of a chunk of layouts, grouped into classes (a task of the design-space build).

    Parameters
    ----------
    spec : ScreenSpec
    layouts : list of Layout
        A chunk of :func:`space_chunks`.

    Returns
    -------
    SpacePart
    """
    classes: dict = {}
    empty: list = []
    n_designs = 0
    with paused_gc():
        for layout in layouts:
            n_designs += _layout_designs(_LayoutStates(spec, layout), classes, empty)
    position = {id(layout): i for i, layout in enumerate(layouts)}

    def compact(d: DesignRecord) -> tuple:
        return position[id(d.layout)], d.clutches, d.detached, d.idle_gears

    key_index: dict = {}
    out = []
    for cls in classes.values():
        out.append((tuple(key_index.setdefault(k, len(key_index)) for k in cls.keys), cls.mode_types,
                    [compact(d) for d in cls.members]))
    return SpacePart(n_designs, list(layouts), list(key_index), out, [compact(d) for d in empty])


class SpaceMerger:
    """The classes of a space, merged chunk by chunk in layout order (the result of a serial build).

    Each key is kept once (a key met again in a later chunk is replaced by
    the first copy), so that the classes of many chunks share their keys.

    Parameters
    ----------
    spec : ScreenSpec
    """

    def __init__(self, spec: ScreenSpec) -> None:
        self.spec = spec
        self.n_designs = 0
        self.classes: dict[tuple[int, ...], DesignClass] = {}
        self.empty: list[DesignRecord] = []
        self._key_id: dict = {}
        self._keys: list = []
        self._types: dict[frozenset, frozenset] = {}  # one copy of each set of mode types

    def add(self, part: SpacePart) -> None:
        """Merge the next chunk's classes (chunks must come in their order for the serial order of classes).

        Parameters
        ----------
        part : SpacePart
        """
        self.n_designs += part.n_designs
        gid = []
        for k in part.keys:
            g = self._key_id.get(k)
            if g is None:
                g = self._key_id[k] = len(self._keys)
                self._keys.append(k)
            gid.append(g)
        lay = part.layouts
        self.empty.extend(DesignRecord(lay[p], c, d, i) for p, c, d, i in part.empty)
        for kidx, types, members in part.classes:
            ident = tuple(gid[i] for i in kidx)
            recs = [DesignRecord(lay[p], c, d, i) for p, c, d, i in members]
            mine = self.classes.get(ident)
            if mine is None:
                self.classes[ident] = DesignClass(tuple(self._keys[g] for g in ident), recs,
                                                  self._types.setdefault(types, types))
            else:
                mine.members.extend(recs)

    def space(self) -> DesignSpace:
        """The merged space, members sorted (fewest clutches, then most idle gears, then name).

        Returns
        -------
        DesignSpace
        """
        out = list(self.classes.values())
        for cls in out:
            if len(cls.members) > 1:  # most classes have one member: no name to format
                cls.members.sort(key=lambda d: (len(d.clutches), -d.idle_gears, d.name))
        return DesignSpace(self.spec, self.n_designs, out, self.empty)


class SpaceCheckpoint(ABC):
    """Where a build keeps its finished chunks and the finished space (:class:`~hevpg_modes.design.screening.result.ResultStore`)."""

    @abstractmethod
    def load_space(self) -> DesignSpace | None:
        """The finished space saved earlier, or None.

        Returns
        -------
        DesignSpace or None
        """

    @abstractmethod
    def save_space(self, space: DesignSpace) -> None:
        """Save the finished space.

        Parameters
        ----------
        space : DesignSpace
        """

    @abstractmethod
    def load_space_part(self, index: int) -> SpacePart | None:
        """Chunk ``index`` saved earlier, or None.

        Parameters
        ----------
        index : int
            Position in :func:`space_chunks`.

        Returns
        -------
        SpacePart or None
        """

    @abstractmethod
    def save_space_part(self, index: int, part: SpacePart) -> None:
        """Save chunk ``index``.

        Parameters
        ----------
        index : int
        part : SpacePart
        """


def build_space(spec: ScreenSpec, progress: Callable[[int], object] | None = None, *, executor: Executor | None = None,
                checkpoint: SpaceCheckpoint | None = None, in_flight: int = 4, chunk: int = LAYOUT_CHUNK,
                layouts: Sequence[Layout] | None = None) -> DesignSpace:
    """Every design of ``spec``, grouped into design classes, built chunk by chunk.

    The layouts go in chunks (:func:`space_chunks`) to ``executor`` (or run
    here), at most ``in_flight`` at once; each chunk's classes are merged as
    it arrives, in chunk order, so the result is that of a serial build and
    no process holds more than its chunks' intermediate structures.

    Parameters
    ----------
    spec : ScreenSpec
    progress : callable, optional
        Called with the number of layouts done after each chunk.
    executor : concurrent.futures.Executor, optional
        Runs the chunks (a process pool, a Dask executor); None: this process.
    checkpoint : SpaceCheckpoint, optional
        Returns the finished space saved by an earlier run, else reuses its
        finished chunks and saves each new one, then the space.
    in_flight : int
        Chunks submitted and not yet merged, at most.
    chunk : int
        Layouts per chunk.
    layouts : list of Layout, optional
        :func:`space_layouts` of ``spec`` when the caller has them already.

    Returns
    -------
    DesignSpace
        Classes in a fixed order (by their smallest member's clutch count,
        then first appearance).
    """
    if checkpoint is not None:
        saved = checkpoint.load_space()
        if saved is not None:
            return saved
    chunks = space_chunks(space_layouts(spec) if layouts is None else layouts, chunk)
    merger = SpaceMerger(spec)
    done_layouts = 0
    pending: deque = deque()
    nxt = 0

    def submit(index):
        part = checkpoint.load_space_part(index) if checkpoint is not None else None
        if part is not None:
            return index, part, True
        if executor is None:
            return index, chunk_designs(spec, chunks[index]), False
        return index, executor.submit(chunk_designs, spec, chunks[index]), False

    with paused_gc():  # for the whole build: re-enabled after each chunk, it walked the growing space each time
        while nxt < len(chunks) or pending:
            while nxt < len(chunks) and len(pending) < max(in_flight, 1):
                pending.append(submit(nxt))
                nxt += 1
            index, part, loaded = pending.popleft()
            if not isinstance(part, SpacePart):
                part = part.result()
            if checkpoint is not None and not loaded:
                checkpoint.save_space_part(index, part)
            merger.add(part)
            done_layouts += len(chunks[index])
            if progress is not None:
                progress(done_layouts)
        space = merger.space()
    if checkpoint is not None:
        checkpoint.save_space(space)
    return space
