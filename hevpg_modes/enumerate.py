"""Exhaustive enumeration of layouts and clutch states for 1-3 planetary gears.

Definitions (``docs/enumeration.md`` states and justifies them):

* A **layout** puts the engine, MG1, MG2 and the output on distinct nodes of
  ``n`` PGs; with ``share="mg2"`` MG2 sits on the output node (thesis 1PG-1),
  with ``share="either"`` MG1 or MG2 may.  Ratios are parameters, not part of
  the layout.  ``links=K`` adds exactly K permanent node-node links between
  different PGs (none by default, as in the thesis): a link set must be a
  forest that never joins two nodes of one PG (that would lock it for good),
  and components then sit on distinct *shafts* (link-joined node groups).
* Two layouts are the **same** when relabelling the PGs maps one onto the
  other (node roles and component labels kept).  :func:`canonical_layout`
  takes the smallest encoding over the ``n!`` relabellings; the tests check it
  against networkx isomorphism of :func:`layout_graph` and brute force.
* A clutch state merges nodes (and ground) into a **partition**.  A gear with
  two of its nodes in one block turns as one piece (Willis), so the partition
  is *closed*: its third node joins that block.  Two clutch sets are the same
  state when they give the same closed partition.
* **Clutch candidates**: every node-node pair and every node-ground pair,
  minus those with the same closed partition as an earlier one (the three
  lock-ups of a PG: the sun-ring one is kept) and minus the brake on the
  output's shaft (it locks the vehicle).  With no links:
  ``C(3n,2) + 3n - 2n - 1`` = 3, 16, 38 (thesis eq. 3.10).
* The **states** of a layout are all closed partitions reachable from subsets
  of its candidates, each with its smallest clutch set (the lexicographically
  first among the smallest), found level by level
  (:func:`reachable_states`).  Each is classified as in
  :func:`hevpg_modes.classify.classify_state` (exactly, through
  :mod:`hevpg_modes.exact_kinematics`); a useful state is **redundant** when a
  state of the same layout reachable with fewer clutches has the same ``K``
  up to a change of basis and the same static ``A*`` (MODE_TYPES.md).

The work is split by layout: :func:`classify_chunk` is a pure function of an
:class:`EnumerationSpec` and a list of layouts, so :func:`run_enumeration`
can hand chunks to any :class:`concurrent.futures.Executor` the caller
passes (a process pool on a laptop, a cluster executor later).  Partition
kinematics are cached per process and shared by every layout.
"""

from __future__ import annotations

import json
import os
import shutil
from collections import Counter
from concurrent.futures import Executor, as_completed
from dataclasses import asdict, dataclass, field
from fractions import Fraction
from itertools import combinations, permutations
from math import comb
from pathlib import Path
from typing import Callable, Iterable, Iterator, Sequence

from .classify import MODE_TYPE_NAMES, USEFUL
from .errors import EnumerationError, HevpgError
from .exact_kinematics import (
    KeyClass,
    classify_key,
    column_space_key,
    component_inertias,
    key_class_cache,
    node_speed_rows,
    ratio_pair,
)
from .topology import Topology, make_topology




ROLES = ("S", "R", "C")
SHARE_OPTIONS = ("none", "mg2", "either")
#: Default ring-to-sun ratios of PG1, PG2, PG3 (2.6 and 2.63 are the thesis's
#: 1PG/2PG values; 2.7 is ours, the thesis's 3PG uses 2 for all).  Distinct
#: ratios are *generic*: equal ratios make two gears joined sun-to-sun and
#: ring-to-ring act as one (their carriers turn together), and k = 2 adds
#: coincident fixed ratios, both of which change the counts (docs/enumeration.md).
#: With generic ratios the classification of a layout does not depend on
#: which PG gets which ratio, so relabelling the PGs is a symmetry.
DEFAULT_RATIOS = (Fraction(13, 5), Fraction(263, 100), Fraction(27, 10))


def default_ratios(n_pgs: int) -> list[tuple[int, int]]:
    """``(R, S)`` of the default ratios for ``n_pgs`` PGs (2.6, 2.63, 2.7, then 2.8, 2.9...)."""
    values = list(DEFAULT_RATIOS[:n_pgs]) + [Fraction(27 + p, 10) for p in range(1, n_pgs - 2)]
    return [ratio_pair(v) for v in values]
#: Short names of the mode types, as used in the tables.
TYPE_SHORT = {
    1: "2EV", 2: "FG1", 3: "IS", 4: "1EV", 5: "CS", 6: "FEG", 7: "PEVT",
    8: "SER", 9: "FG2", 10: "EVTs", 11: "EV2", 12: "OS", 13: "CS3", 14: "ENG",
}
#: Aliases accepted in design requirements (each a set of acceptable types).
REQUIREMENT_ALIASES: dict[str, frozenset[int]] = {
    "ev": frozenset({1, 4, 11}),
    "1ev": frozenset({4}),
    "2ev": frozenset({1}),
    "fixed-gear": frozenset({2, 9, 14}),
    "input-split": frozenset({3}),
    "output-split": frozenset({12}),
    "compound-split": frozenset({5, 13}),
    "series": frozenset({8}),
    "engine-only": frozenset({14}),
    "evt": frozenset({3, 5, 7, 10, 12, 13}),
}


# ---------------------------------------------------------------------------
# nodes and layouts
# ---------------------------------------------------------------------------


def node_short(i: int) -> str:
    """Short name of node ``i``: ``S1``, ``R1``, ``C1``, ``S2``... (gear p has nodes 3p..3p+2)."""
    return f"{ROLES[i % 3]}{i // 3 + 1}"


def node_name(i: int) -> str:
    """Topology node name of node ``i``: ``PG1.S``..."""
    return f"PG{i // 3 + 1}.{ROLES[i % 3]}"


@dataclass(frozen=True, order=True)
class Layout:
    """Components and permanent links of a gearbox of ``n_pgs`` PGs.

    Attributes
    ----------
    n_pgs : int
    output, engine, mg1, mg2 : int
        Node of each component (node ``3p + r`` is role ``S, R, C`` of gear
        ``p``); a component on a linked shaft is given on the shaft's first node.
    links : tuple of (int, int)
        Permanent node-node links, each sorted, the tuple sorted.
    """

    n_pgs: int
    output: int
    engine: int
    mg1: int
    mg2: int
    links: tuple[tuple[int, int], ...] = ()

    @property
    def components(self) -> tuple[int, int, int, int]:
        """Nodes of (output, engine, mg1, mg2), the order of :data:`COMPONENTS`."""
        return (self.output, self.engine, self.mg1, self.mg2)

    @property
    def label(self) -> str:
        """E.g. ``e=C1 mg1=S1 mg2=R1 out=R1`` (plus `` links=S1-S2`` if any)."""
        text = f"e={node_short(self.engine)} mg1={node_short(self.mg1)} mg2={node_short(self.mg2)} out={node_short(self.output)}"
        if self.links:
            text += " links=" + ",".join(f"{node_short(a)}-{node_short(b)}" for a, b in self.links)
        return text

    @property
    def name(self) -> str:
        """A topology name: ``3PG_e-C1_mg1-S1_mg2-R1_out-R1[_L-S1-S2...]``."""
        text = (
            f"{self.n_pgs}PG_e-{node_short(self.engine)}_mg1-{node_short(self.mg1)}"
            f"_mg2-{node_short(self.mg2)}_out-{node_short(self.output)}"
        )
        for a, b in self.links:
            text += f"_L-{node_short(a)}-{node_short(b)}"
        return text

    def base_labels(self) -> tuple[int, ...]:
        """Closed partition of the permanent links alone (see :func:`join`)."""
        labels = tuple(range(3 * self.n_pgs + 1))
        for a, b in self.links:
            labels = join(labels, a, b, self.n_pgs)
        return labels

    def to_topology(
        self,
        clutches: Sequence[tuple[int, int]] = (),
        ratios: Sequence | None = None,
        name: str | None = None,
        final_drive="3.95",
    ) -> Topology:
        """The :class:`Topology` of this layout with the given clutch candidates.

        Clutches are named as in :func:`candidate_name` (``S1-R2``, ``C1-gnd``).
        """
        ratios = _ratio_list(ratios, self.n_pgs)
        ground = 3 * self.n_pgs
        data = {
            "name": name or self.name,
            "gears": [{"name": f"PG{p + 1}", "ring_to_sun": _ratio_value(ratios[p])} for p in range(self.n_pgs)],
            "components": {
                "engine": node_name(self.engine),
                "mg1": node_name(self.mg1),
                "mg2": node_name(self.mg2),
                "output": node_name(self.output),
            },
            "links": [[node_name(a), node_name(b)] for a, b in self.links],
            "clutches": {
                candidate_name(c, self.n_pgs): [node_name(c[0]), "ground" if c[1] == ground else node_name(c[1])]
                for c in clutches
            },
            "final_drive": final_drive,
        }
        return make_topology(data)


def _ratio_value(pair: tuple[int, int]):
    R, S = pair
    q = Fraction(R, S)
    if q.denominator == 1:
        return q.numerator
    as_float = float(q)
    return as_float if Fraction(repr(as_float)) == q else f"{q.numerator}/{q.denominator}"


def _ratio_list(ratios, n: int) -> list[tuple[int, int]]:
    if ratios is None:
        return default_ratios(n)
    out = []
    for r in ratios:
        out.append(tuple(r) if isinstance(r, tuple) and len(r) == 2 and all(isinstance(x, int) for x in r) else ratio_pair(r))
    if len(out) == 1:
        out = out * n
    if len(out) != n:
        raise EnumerationError(f"give one ratio or {n} ratios (one per PG), got {len(out)}")
    return out


def candidate_name(candidate: tuple[int, int], n_pgs: int) -> str:
    """``S1-R2`` for a node-node clutch, ``C1-gnd`` for a brake."""
    a, b = candidate
    return f"{node_short(a)}-gnd" if b == 3 * n_pgs else f"{node_short(a)}-{node_short(b)}"


# --- closed partitions ------------------------------------------------------


def join(labels: Sequence[int], a: int, b: int, n_pgs: int) -> tuple[int, ...]:
    """Closed partition after joining elements ``a`` and ``b`` (``3 n`` = ground).

    ``labels[i]`` is the smallest element of the block of element ``i``
    (nodes ``0 .. 3n-1``, ground last).  After the join, any gear with two
    nodes in one block gets its third node in that block too (a gear with two
    nodes joined turns as one piece; two nodes held hold the third), repeated
    until nothing changes.
    """
    la, lb = labels[a], labels[b]
    if la == lb:
        return tuple(labels)
    lo, hi = (la, lb) if la < lb else (lb, la)
    lab = [lo if x == hi else x for x in labels]
    changed = True
    while changed:
        changed = False
        for p in range(n_pgs):
            s, r, c = lab[3 * p], lab[3 * p + 1], lab[3 * p + 2]
            if (s == r or s == c or r == c) and not (s == r == c):
                merged = {s, r, c}
                low = min(merged)
                lab = [low if x in merged else x for x in lab]
                changed = True
    return tuple(lab)


def partition_text(labels: Sequence[int], n_pgs: int) -> str:
    """Readable partition: ``{S1,R2} {C1,gnd}`` (singleton nodes omitted)."""
    blocks: dict[int, list[str]] = {}
    for i, lab in enumerate(labels):
        blocks.setdefault(lab, []).append("gnd" if i == 3 * n_pgs else node_short(i))
    shown = [b for b in blocks.values() if len(b) > 1]
    return " ".join("{" + ",".join(b) + "}" for b in shown) or "(none)"


def _shafts(links: Sequence[tuple[int, int]], n_pgs: int) -> list[tuple[int, ...]]:
    labels = tuple(range(3 * n_pgs + 1))
    for a, b in links:
        labels = join(labels, a, b, n_pgs)
    groups: dict[int, list[int]] = {}
    for i in range(3 * n_pgs):
        groups.setdefault(labels[i], []).append(i)
    return [tuple(g) for _, g in sorted(groups.items())]


def valid_link_sets(n_pgs: int, n_links: int) -> list[tuple[tuple[int, int], ...]]:
    """Sets of ``n_links`` permanent links between different PGs.

    A valid set is a forest (no link implied by the others) in which no shaft
    holds two nodes of one PG (that PG would be locked permanently).
    """
    if n_links == 0:
        return [()]
    pairs = [(a, b) for a, b in combinations(range(3 * n_pgs), 2) if a // 3 != b // 3]
    out = []
    for subset in combinations(pairs, n_links):
        shafts = _shafts(subset, n_pgs)
        if len(shafts) != 3 * n_pgs - n_links:
            continue  # a cycle, or a PG closed by the links
        if any(len({i // 3 for i in s}) < len(s) for s in shafts):
            continue
        out.append(subset)
    return out


def labelled_layouts(n_pgs: int, share: str = "none", links: int = 0) -> list[Layout]:
    """All labelled layouts (no relabelling), in a fixed order.

    With no links: ``P(3n, 4)`` for ``share="none"`` (360, 3024 for n = 2, 3),
    ``P(3n, 3)`` with MG2 on the output (6 for n = 1), twice that for
    ``share="either"`` (12 for n = 1).
    """
    _check_basic(n_pgs, share, links)
    out = []
    for link_set in valid_link_sets(n_pgs, links):
        shafts = [s[0] for s in _shafts(link_set, n_pgs)]
        for out_node, e, m1 in permutations(shafts, 3):
            if share == "none":
                for m2 in shafts:
                    if m2 not in (out_node, e, m1):
                        out.append(Layout(n_pgs, out_node, e, m1, m2, link_set))
            else:
                out.append(Layout(n_pgs, out_node, e, m1, out_node, link_set))
                if share == "either":
                    out.append(Layout(n_pgs, out_node, e, out_node, m1, link_set))
    return sorted(out, key=_encoding)


def _check_basic(n_pgs: int, share: str, links: int) -> None:
    if not isinstance(n_pgs, int) or n_pgs < 1:
        raise EnumerationError(f"--pgs must be a positive integer, got {n_pgs!r}")
    if share not in SHARE_OPTIONS:
        raise EnumerationError(f"share must be one of {SHARE_OPTIONS}, got {share!r}")
    if not isinstance(links, int) or links < 0:
        raise EnumerationError(f"--links must be a non-negative integer, got {links!r}")
    if share == "none" and 3 * n_pgs - links < 4:
        raise EnumerationError(
            f"{n_pgs} PG(s) with {links} link(s) leave {3 * n_pgs - links} shafts for 4 components; "
            "put MG2 on the output (--mg2-on-output, as in the thesis's 1PG-1) or use more PGs"
        )
    if links and n_pgs < 2:
        raise EnumerationError("permanent links join two PGs: --links needs --pgs 2 or more")
    if links > 2 * (n_pgs - 1):
        raise EnumerationError(f"at most {2 * (n_pgs - 1)} links keep every PG free for {n_pgs} PGs, got {links}")


def _relabel(layout: Layout, pg_perm: Sequence[int]) -> Layout:
    """The layout with gear ``p`` renamed ``pg_perm[p]`` (roles kept)."""
    n = layout.n_pgs

    def m(i: int) -> int:
        return 3 * pg_perm[i // 3] + i % 3

    links = tuple(sorted(tuple(sorted((m(a), m(b)))) for a, b in layout.links))
    first = {}
    for shaft in _shafts(links, n):
        for i in shaft:
            first[i] = shaft[0]
    comps = [first[m(i)] for i in layout.components]
    return Layout(n, comps[0], comps[1], comps[2], comps[3], links)


def _encoding(layout: Layout) -> tuple:
    return (layout.components, layout.links)


def canonical_layout(layout: Layout) -> Layout:
    """Representative of the layout's class: the smallest encoding over all PG relabellings.

    Node roles are kept, so the only symmetries are the ``n!`` permutations
    of the PGs; the smallest ``(output, engine, mg1, mg2, links)`` tuple over
    them is a canonical form (it puts the output on PG1).
    """
    images = [_relabel(layout, p) for p in permutations(range(layout.n_pgs))]
    return min(images, key=_encoding)


def unique_layouts(n_pgs: int, share: str = "none", links: int = 0) -> list[Layout]:
    """One canonical representative per class of layouts equal up to PG relabelling.

    Sorted by link set, then by the nodes of (output, engine, mg1, mg2): the
    order of ``layout_id`` in every result.
    """
    reps = {canonical_layout(l) for l in labelled_layouts(n_pgs, share, links)}
    return sorted(reps, key=_listing_order)


def _listing_order(layout: Layout) -> tuple:
    # grouped by link set, then by output node: layouts in a row share a state table
    return (layout.links, layout.components)


def layout_graph(layout: Layout):
    """Labelled graph of a layout for networkx isomorphism.

    Vertices: the 3n nodes (attribute ``label`` = role S/R/C) and one vertex
    per component (``label`` = its name), joined to every node of its shaft.
    Edges (attribute ``kind``): ``gear`` (the three node pairs of each PG),
    ``link`` (permanent links), ``comp`` (component to node).  An isomorphism
    keeping labels and kinds maps gear triangles to gear triangles with roles
    kept, i.e. it is a PG relabelling, and conversely.
    """
    import networkx as nx

    g = nx.Graph()
    n = layout.n_pgs
    for i in range(3 * n):
        g.add_node(i, label=ROLES[i % 3])
    for p in range(n):
        for a, b in combinations(range(3 * p, 3 * p + 3), 2):
            g.add_edge(a, b, kind="gear")
    for a, b in layout.links:
        g.add_edge(a, b, kind="link")
    shaft_of = {i: s for s in _shafts(layout.links, n) for i in s}
    for comp, node in zip(("output", "engine", "mg1", "mg2"), layout.components):
        g.add_node(comp, label=comp)
        for i in shaft_of[node]:
            g.add_edge(comp, i, kind="comp")
    return g


def layout_classes_networkx(layouts: Sequence[Layout]) -> list[list[Layout]]:
    """Classes of isomorphic layouts by networkx (WL hash buckets, then VF2)."""
    import networkx as nx
    from networkx.algorithms.isomorphism import categorical_edge_match, categorical_node_match

    node_match = categorical_node_match("label", None)
    edge_match = categorical_edge_match("kind", None)
    buckets: dict[str, list[tuple[object, list[Layout]]]] = {}
    for layout in layouts:
        g = layout_graph(layout)
        h = nx.weisfeiler_lehman_graph_hash(g, node_attr="label", edge_attr="kind")
        for rep_graph, members in buckets.setdefault(h, []):
            if nx.is_isomorphic(g, rep_graph, node_match=node_match, edge_match=edge_match):
                members.append(layout)
                break
        else:
            buckets[h].append((g, [layout]))
    return [members for bucket in buckets.values() for _, members in bucket]


# ---------------------------------------------------------------------------
# clutch candidates and states
# ---------------------------------------------------------------------------


def clutch_candidates(layout: Layout) -> tuple[tuple[int, int], ...]:
    """Distinct clutch candidates of a layout (node pairs, then brakes; ground = ``3n``).

    Every node-node and node-ground pair is tried; one is dropped when it
    adds nothing to the permanent links, when its closed partition equals
    that of a candidate kept before it (the in-gear lock-ups are tried first,
    sun-ring before sun-carrier and ring-carrier, so each PG keeps ``S-R``),
    or when it is the brake on the output's shaft (the vehicle is then locked).
    """
    n = layout.n_pgs
    ground = 3 * n
    base = layout.base_labels()
    lockups = [(3 * p + a, 3 * p + b) for p in range(n) for a, b in ((0, 1), (0, 2), (1, 2))]
    pairs = lockups + [(a, b) for a, b in combinations(range(3 * n), 2) if a // 3 != b // 3]
    brakes = [(a, ground) for a in range(3 * n)]
    seen = {base}
    kept = []
    for a, b in pairs + brakes:
        new = join(base, a, b, n)
        if new in seen:
            continue
        if b == ground and new[layout.output] == new[ground]:
            continue
        seen.add(new)
        kept.append((a, b))
    return tuple(sorted(kept, key=lambda c: (c[1] == ground, c)))


def candidate_count_formula(n_pgs: int) -> int:
    """Thesis eq. 3.10: ``C(3n, 2) + 3n - 2n - 1`` (3, 16, 38 for n = 1, 2, 3)."""
    return comb(3 * n_pgs, 2) + 3 * n_pgs - 2 * n_pgs - 1


def reachable_states(
    base: tuple[int, ...], candidates: Sequence[tuple[int, int]], n_pgs: int, max_clutches: int | None = None
) -> list[tuple[tuple[int, ...], tuple[int, ...]]]:
    """Every closed partition reachable from subsets of ``candidates``.

    Returns ``(labels, clutches)`` pairs sorted by number of clutches then
    clutch indices; ``clutches`` (indices into ``candidates``) is the
    lexicographically first of the smallest clutch sets giving the partition.

    Level k extends each level-(k-1) state by the candidates after its last
    one.  That finds the right set: removing the last clutch of the first
    smallest set of a partition leaves the first smallest set of its
    sub-partition (a smaller or earlier set there, plus the removed clutch,
    would give the partition with a smaller or earlier set).
    """
    seen: dict[tuple[int, ...], tuple[int, ...]] = {base: ()}
    level = [base]
    out = [(base, ())]
    depth = 0
    while level and (max_clutches is None or depth < max_clutches):
        depth += 1
        found: dict[tuple[int, ...], tuple[int, ...]] = {}
        for labels in level:
            chosen = seen[labels]
            start = chosen[-1] + 1 if chosen else 0
            for ci in range(start, len(candidates)):
                a, b = candidates[ci]
                new = join(labels, a, b, n_pgs)
                if new in seen:
                    continue
                s = chosen + (ci,)
                old = found.get(new)
                if old is None or s < old:
                    found[new] = s
        level = sorted(found, key=found.__getitem__)
        seen.update(found)
        out.extend((lab, found[lab]) for lab in level)
    return out


# ---------------------------------------------------------------------------
# the enumeration request
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class EnumerationSpec:
    """What to enumerate (hashable, picklable: a worker recomputes its caches from it).

    Attributes
    ----------
    n_pgs : int
    share : str
        ``"none"`` (four distinct nodes), ``"mg2"`` (MG2 on the output node)
        or ``"either"`` (MG1 or MG2 on the output node).
    links : int
        Exactly this many permanent links between PGs.
    ratios : tuple of (int, int)
        ``(R, S)`` ring and sun teeth of each PG (default :func:`default_ratios`).
    max_dof : int
        States with more independent speeds are infeasible (MODE_TYPES.md: 3).
    max_clutches : int or None
        Only states with at most this many clutches (None: every state).
    final_drive : str
        Enters the vehicle inertia reflected to the output (the static ``A*``).
    """

    n_pgs: int
    share: str = "none"
    links: int = 0
    ratios: tuple[tuple[int, int], ...] = ()
    max_dof: int = 3
    max_clutches: int | None = None
    final_drive: str = "3.95"

    def __post_init__(self):
        _check_basic(self.n_pgs, self.share, self.links)
        if not self.ratios:
            object.__setattr__(self, "ratios", tuple(default_ratios(self.n_pgs)))
        if len(self.ratios) != self.n_pgs:
            raise EnumerationError(f"give {self.n_pgs} ratios (one per PG), got {len(self.ratios)}")
        if not isinstance(self.max_dof, int) or self.max_dof < 1:
            raise EnumerationError(f"--max-dof must be a positive integer, got {self.max_dof!r}")
        if self.max_clutches is not None and (not isinstance(self.max_clutches, int) or self.max_clutches < 0):
            raise EnumerationError(f"--max-clutches must be a non-negative integer, got {self.max_clutches!r}")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["ratios"] = [f"{R}/{S}" for R, S in self.ratios]
        return d


def make_spec(
    n_pgs: int,
    mg2_on_output: bool = False,
    either_mg_on_output: bool = False,
    links: int = 0,
    ratio: str | float | Sequence | None = None,
    max_dof: int = 3,
    max_clutches: int | None = None,
) -> EnumerationSpec:
    """Build an :class:`EnumerationSpec` from CLI-style options.

    ``ratio`` is one ratio for every PG or one per PG (``"2.6,2.63"``); decimals
    are read exactly (2.63 = 263/100).
    """
    share = "either" if either_mg_on_output else "mg2" if mg2_on_output else "none"
    if isinstance(ratio, str):
        ratio = [r.strip() for r in ratio.split(",") if r.strip()]
    elif ratio is not None and not isinstance(ratio, (list, tuple)):
        ratio = [ratio]
    try:
        ratios = _ratio_list(ratio, n_pgs) if isinstance(n_pgs, int) and n_pgs >= 1 else ()
    except (ValueError, ZeroDivisionError) as exc:
        if isinstance(exc, EnumerationError):
            raise
        raise EnumerationError(f"--ratio must be numbers > 1 (ring teeth / sun teeth), got {ratio!r}") from exc
    return EnumerationSpec(n_pgs, share, links, tuple(ratios), max_dof, max_clutches)


# ---------------------------------------------------------------------------
# design requirements
# ---------------------------------------------------------------------------


def parse_requirements(text: str | Iterable) -> tuple[frozenset[int], ...]:
    """Parse ``"ev,input-split,fixed-gear"`` (ids, names or aliases; ``a|b`` = either).

    Aliases: see :data:`REQUIREMENT_ALIASES` (``ev`` = {1EV, 2EV, EV 2 DoF},
    ``fixed-gear`` = {2, 9, 14}: dof 1 with the engine coupled).
    """
    items = [t.strip() for t in text.split(",")] if isinstance(text, str) else list(text)
    names = {v.lower(): k for k, v in MODE_TYPE_NAMES.items()}
    names.update({v.lower(): k for k, v in TYPE_SHORT.items()})
    out = []
    for item in items:
        if isinstance(item, (set, frozenset)):
            out.append(frozenset(int(x) for x in item))
            continue
        if isinstance(item, int):
            item = str(item)
        if not item:
            continue
        acc: set[int] = set()
        for alt in item.split("|"):
            key = alt.strip().lower().replace("_", "-")
            if key.isdigit() and int(key) in MODE_TYPE_NAMES:
                acc.add(int(key))
            elif key in REQUIREMENT_ALIASES:
                acc |= REQUIREMENT_ALIASES[key]
            elif key.replace("-", " ") in names or key in names:
                acc.add(names.get(key.replace("-", " "), names.get(key)))
            else:
                raise EnumerationError(
                    f"unknown mode type {alt.strip()!r}; give an id 1-14, a name such as 'input split', "
                    f"or an alias {sorted(REQUIREMENT_ALIASES)}"
                )
        out.append(frozenset(acc))
    if not out:
        raise EnumerationError("give at least one mode type to reach")
    return tuple(out)


@dataclass(frozen=True)
class DesignRequest:
    """Layouts that reach every requirement with at most ``max_clutches`` clutches in total."""

    requirements: tuple[frozenset[int], ...]
    max_clutches: int = 3
    limit_per_layout: int = 5
    #: Also count the engine-off operating mode of a state (MODE_TYPES.md:
    #: zero engine torque, engine held at rest where the kinematics allow),
    #: e.g. the Prius's no-clutch state gives 1EV with the engine off.
    engine_off: bool = False


@dataclass(frozen=True)
class Design:
    """A layout with a clutch set that realises every required mode type.

    Attributes
    ----------
    layout : Layout
    clutches : tuple of (int, int)
        The clutches of the gearbox (candidates), at most the requested number.
    states : tuple of (frozenset of int, tuple of str, int, bool)
        Per requirement: the acceptable types, the clutches engaged to reach it
        (names), the type reached and whether it is the engine-off operating
        mode of that clutch state.
    ratios : tuple of (int, int)
    """

    layout: Layout
    clutches: tuple[tuple[int, int], ...]
    states: tuple[tuple[frozenset, tuple[str, ...], int, bool], ...]
    ratios: tuple[tuple[int, int], ...]

    def to_topology(self, name: str | None = None) -> Topology:
        return self.layout.to_topology(self.clutches, self.ratios, name=name)

    def summary(self) -> str:
        n = self.layout.n_pgs
        cl = ", ".join(candidate_name(c, n) for c in self.clutches)
        modes = "; ".join(
            f"{TYPE_SHORT[t]}{' (engine off)' if off else ''}: {'+'.join(s) or 'none'}" for _, s, t, off in self.states
        )
        return f"{self.layout.label} | clutches {cl} | {modes}"


def _designs_for_layout(layout, candidates, records, request: DesignRequest, ratios) -> list[Design]:
    """Smallest clutch sets realising every requirement.

    ``records``: ``(type, clutch indices, engine_off)`` of the useful and
    redundant states (and, if asked, their engine-off operating modes).
    """
    k = request.max_clutches
    options = []
    for req in request.requirements:
        opts = sorted({s for t, s, _ in records if t in req and len(s) <= k}, key=lambda s: (len(s), s))
        if not opts:
            return []
        options.append(opts)
    order = sorted(range(len(options)), key=lambda i: len(options[i]))
    unions: dict[frozenset, tuple] = {frozenset(): ()}
    for i in order:
        new: dict[frozenset, tuple] = {}
        for u, chosen in unions.items():
            for s in options[i]:
                v = u.union(s)
                if len(v) <= k and v not in new:
                    new[v] = chosen + ((i, s),)
        unions = new
        if not unions:
            return []
    best = min(len(u) for u in unions)
    found = sorted((tuple(sorted(u)), ch) for u, ch in unions.items() if len(u) == best)
    type_of: dict = {}
    for t, s, off in records:
        type_of.setdefault(s, []).append((t, off))
    designs = []
    for u, chosen in found[: request.limit_per_layout]:
        per_req = dict(chosen)
        states = []
        for i, req in enumerate(request.requirements):
            t, off = next((t, off) for t, off in type_of[per_req[i]] if t in req)
            names = tuple(candidate_name(candidates[c], layout.n_pgs) for c in per_req[i])
            states.append((req, names, t, off))
        states = tuple(states)
        designs.append(Design(layout, tuple(candidates[c] for c in u), states, tuple(ratios)))
    return designs


# ---------------------------------------------------------------------------
# classification of layouts (the worker side)
# ---------------------------------------------------------------------------


@dataclass
class LayoutResult:
    """States of one layout.

    Attributes
    ----------
    layout : Layout
    n_candidates : int
    counts : dict
        ``states``, ``useful``, ``infeasible``, ``redundant``.
    by_type : dict[str, int]
        Useful states per type id (``"unclassified"`` for none).
    min_clutches_by_type : dict[str, int]
        Fewest clutches reaching each type.
    rows : list of (str, int, KeyClass)
        Useful states: clutch label (``S1-R2+C1-gnd``, ``none``), number of
        clutches, classification.  Empty when rows were not kept.
    designs : list of Design
    """

    layout: Layout
    n_candidates: int
    counts: dict
    by_type: dict
    min_clutches_by_type: dict
    rows: list = field(default_factory=list, repr=False)
    designs: list = field(default_factory=list, repr=False)

    def to_record(self) -> dict:
        """JSON-able summary (without rows), used by the resumable output."""
        return {
            "layout": self.layout.label,
            "n_candidates": self.n_candidates,
            "counts": self.counts,
            "by_type": self.by_type,
            "min_clutches_by_type": self.min_clutches_by_type,
            "designs": [
                {
                    "clutches": [list(c) for c in d.clutches],
                    "states": [[sorted(r), list(s), t, off] for r, s, t, off in d.states],
                }
                for d in self.designs
            ],
        }


# per-process caches (each worker fills its own; nothing is shared or locked)
_STATE_TABLES: dict = {}
_NODE_ROWS: dict = {}


def _state_table(base, candidates, n_pgs, max_clutches, ratios):
    """Reachable states of a candidate set with their node speed rows (cached)."""
    key = (base, candidates, max_clutches, ratios)
    table = _STATE_TABLES.get(key)
    if table is None:
        states = reachable_states(base, candidates, n_pgs, max_clutches)
        rows = []
        for labels, _ in states:
            rk = (labels, ratios)
            r = _NODE_ROWS.get(rk)
            if r is None:
                r = _NODE_ROWS[rk] = node_speed_rows(labels, ratios)
            rows.append(r)
        names = {}
        labels_out = []
        for labels, cl in states:
            text = "+".join(candidate_name(candidates[c], n_pgs) for c in cl) or "none"
            labels_out.append((text, len(cl), cl))
        table = (tuple(labels_out), tuple(rows))
        if len(_STATE_TABLES) > 64:
            _STATE_TABLES.clear()
        _STATE_TABLES[key] = table
    return table


def classify_layout(
    spec: EnumerationSpec,
    layout: Layout,
    keep_rows: bool = True,
    design: DesignRequest | None = None,
    candidates: Sequence[tuple[int, int]] | None = None,
) -> LayoutResult:
    """Enumerate and classify every state of one layout.

    Useful states keep their order (clutch count, then clutch indices); a
    useful state whose ``K`` column space (equivalently ``K`` up to basis and
    static ``A*``) was already reached with fewer clutches is redundant.
    ``candidates`` restricts the clutches (default :func:`clutch_candidates`).
    """
    n = layout.n_pgs
    candidates = clutch_candidates(layout) if candidates is None else tuple(candidates)
    table_names, table_rows = _state_table(layout.base_labels(), candidates, n, spec.max_clutches, spec.ratios)
    inertias = component_inertias(spec.final_drive)
    cache = key_class_cache(inertias, spec.max_dof)
    o, e, m1, m2 = layout.components
    first_count: dict = {}
    n_useful = n_inf = n_red = 0
    by_type: Counter = Counter()
    min_by_type: dict = {}
    rows = []
    records = []  # (type, clutch indices) of useful and redundant states, for designs
    max_dof = spec.max_dof
    for (text, count, cl), R in zip(table_names, table_rows):
        ro = R[o]
        if not any(ro):  # output held: vehicle locked, infeasible whatever the rest
            n_inf += 1
            continue
        key = column_space_key((ro, R[e], R[m1], R[m2]))
        kc = cache.get(key)
        if kc is None:
            kc = classify_key(key, inertias, max_dof)
        if kc.status != USEFUL:
            n_inf += 1
            continue
        first = first_count.get(key)
        if first is not None and first < count:
            n_red += 1
            if design is not None:
                _design_records(records, kc, cl, design)
            continue
        if first is None:
            first_count[key] = count
        n_useful += 1
        tkey = str(kc.mode_type) if kc.mode_type is not None else "unclassified"
        by_type[tkey] += 1
        if tkey not in min_by_type:
            min_by_type[tkey] = count
        if keep_rows:
            rows.append((text, count, kc))
        if design is not None:
            _design_records(records, kc, cl, design)
    counts = {"states": len(table_rows), "useful": n_useful, "infeasible": n_inf, "redundant": n_red}
    designs = _designs_for_layout(layout, candidates, records, design, spec.ratios) if design else []
    return LayoutResult(layout, len(candidates), counts, dict(by_type), min_by_type, rows, designs)


def _design_records(records: list, kc: KeyClass, cl: tuple, design: DesignRequest) -> None:
    if kc.mode_type is not None:
        records.append((kc.mode_type, cl, False))
    if design.engine_off and kc.engine_off_type is not None:
        records.append((kc.engine_off_type, cl, True))


def classify_chunk(
    spec: EnumerationSpec, layouts: Sequence[Layout], keep_rows: bool = True, design: DesignRequest | None = None
) -> list[LayoutResult]:
    """Worker task: :func:`classify_layout` for each layout of a chunk (picklable, pure)."""
    return [classify_layout(spec, l, keep_rows, design) for l in layouts]


# ---------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------

ROW_COLUMNS = [
    "layout_id", "layout", "output_node", "engine_node", "mg1_node", "mg2_node", "links",
    "clutches", "n_clutches", "dof", "mode_type", "mode_name", "engine_off_type",
    "free_speeds", "free_torques", "n_controls",
]


def _rows_frame(layout_id: int, result: LayoutResult):
    import pandas as pd

    lay = result.layout
    links = ",".join(f"{node_short(a)}-{node_short(b)}" for a, b in lay.links)
    data = {c: [] for c in ROW_COLUMNS}
    for text, count, kc in result.rows:
        data["clutches"].append(text)
        data["n_clutches"].append(count)
        data["dof"].append(kc.dof)
        data["mode_type"].append(kc.mode_type)
        data["mode_name"].append(kc.mode_name)
        data["engine_off_type"].append(kc.engine_off_type)
        data["free_speeds"].append(",".join(kc.free_speeds))
        data["free_torques"].append(",".join(kc.free_torques))
        data["n_controls"].append(len(kc.free_speeds) + len(kc.free_torques))
    m = len(result.rows)
    data["layout_id"] = [layout_id] * m
    data["layout"] = [lay.label] * m
    data["output_node"] = [node_short(lay.output)] * m
    data["engine_node"] = [node_short(lay.engine)] * m
    data["mg1_node"] = [node_short(lay.mg1)] * m
    data["mg2_node"] = [node_short(lay.mg2)] * m
    data["links"] = [links] * m
    frame = pd.DataFrame(data, columns=ROW_COLUMNS)
    for col in ("mode_type", "engine_off_type"):
        frame[col] = frame[col].astype("Int64")
    for col in ("layout_id", "n_clutches", "dof", "n_controls"):
        frame[col] = frame[col].astype("int64")
    return frame


@dataclass
class EnumerationResult:
    """Everything :func:`run_enumeration` found.

    Attributes
    ----------
    spec : EnumerationSpec
    labelled_layouts : int
    layouts : list of Layout
        The unique layouts (canonical representatives), in order.
    results : list of LayoutResult
        One per unique layout, same order (rows kept only if asked).
    clutch_candidates : int
        Candidates per layout with no permanent links.
    """

    spec: EnumerationSpec
    labelled_layouts: int
    layouts: list
    results: list
    clutch_candidates: int

    def summary(self) -> dict:
        """The ``hevpg enumerate --json`` object."""
        status = Counter()
        types = Counter()
        for r in self.results:
            for k in ("useful", "infeasible", "redundant"):
                status[k] += r.counts[k]
            types.update(r.by_type)
        states = sum(r.counts["states"] for r in self.results)
        return {
            "pgs": self.spec.n_pgs,
            "labelled_layouts": self.labelled_layouts,
            "unique_layouts": len(self.layouts),
            "clutch_candidates": self.clutch_candidates,
            "states": states,
            "by_status": {k: status[k] for k in ("useful", "infeasible", "redundant")},
            "by_type": {k: types[k] for k in sorted(types, key=_type_sort)},
        }

    def to_frame(self):
        """One row per unique layout x useful state (columns :data:`ROW_COLUMNS`)."""
        import pandas as pd

        frames = [_rows_frame(i, r) for i, r in enumerate(self.results)]
        if not frames:
            return pd.DataFrame(columns=ROW_COLUMNS)
        return pd.concat(frames, ignore_index=True)

    def mode_table(self):
        """The mode classification table: per unique layout, the fewest clutches reaching each type.

        Columns: ``layout``, ``useful`` (useful states), then one column per
        mode type (short names, :data:`TYPE_SHORT`) with the smallest number of
        engaged clutches that reaches it (<NA>: unreachable).
        """
        import pandas as pd

        rows = []
        for i, r in enumerate(self.results):
            row = {"layout_id": i, "layout": r.layout.label, "useful": r.counts["useful"]}
            for t, short in TYPE_SHORT.items():
                row[short] = r.min_clutches_by_type.get(str(t))
            row["n_types"] = sum(1 for t in TYPE_SHORT if str(t) in r.min_clutches_by_type)
            rows.append(row)
        frame = pd.DataFrame(rows)
        for short in TYPE_SHORT.values():
            if short in frame:
                frame[short] = frame[short].astype("Int64")
        return frame

    def by_type_layouts(self) -> dict[str, int]:
        """Number of unique layouts reaching each type."""
        c = Counter()
        for r in self.results:
            c.update(r.by_type.keys())
        return {k: c[k] for k in sorted(c, key=_type_sort)}

    def designs(self) -> list[Design]:
        return [d for r in self.results for d in r.designs]


def _type_sort(k: str):
    return (0, int(k)) if k.isdigit() else (1, 0)


# ---------------------------------------------------------------------------
# resumable output
# ---------------------------------------------------------------------------


def parquet_engine() -> str | None:
    """Name of an installed parquet engine for pandas (``pyarrow``, ``fastparquet``) or None."""
    import importlib.util

    for name in ("pyarrow", "fastparquet"):
        if importlib.util.find_spec(name) is not None:
            return name
    return None


class ResultWriter:
    """Stream result rows to ``.csv`` or ``.parquet``, resumable after an interruption.

    Rows of each finished chunk go to ``<out>.partial/part-NNNNN.<ext>`` and the
    chunk's layouts (with their counts) to ``<out>.partial/done.jsonl``, in
    that order, so a restart with the same request skips the layouts listed
    there.  :meth:`finish` concatenates the parts into ``<out>`` in layout order
    and removes the folder.
    """

    def __init__(self, path: str | Path, spec: EnumerationSpec):
        self.path = Path(path)
        self.fmt = self.path.suffix.lower().lstrip(".")
        if self.fmt not in ("csv", "parquet"):
            raise EnumerationError(f"--out must end in .csv or .parquet, got {str(self.path)!r}")
        if self.fmt == "parquet" and parquet_engine() is None:
            raise EnumerationError(
                "writing .parquet needs a parquet engine (pip install pyarrow); "
                f"no engine is installed, so write a .csv instead of {str(self.path)!r}"
            )
        self.partial = Path(str(self.path) + ".partial")
        self.spec_dict = spec.to_dict()
        self.done: dict[int, dict] = {}
        if self.partial.exists():
            spec_file = self.partial / "spec.json"
            old = json.loads(spec_file.read_text()) if spec_file.exists() else None
            if old != self.spec_dict:
                raise EnumerationError(
                    f"{str(self.partial)!r} holds partial results of another request ({old}); "
                    "delete it or choose another --out"
                )
            parts = set()
            done_file = self.partial / "done.jsonl"
            if done_file.exists():
                for line in done_file.read_text().splitlines():
                    try:
                        rec = json.loads(line)
                    except json.JSONDecodeError:
                        break  # a line cut by the interruption: that chunk is redone
                    self.done[int(rec["layout_id"])] = rec
                    parts.add(rec["part"])
                # rewrite the file without a truncated last line
                done_file.write_text("".join(json.dumps(r) + "\n" for r in self.done.values()))
            for p in self.partial.glob("part-*"):
                if p.name not in parts:
                    p.unlink()
        else:
            self.partial.mkdir(parents=True)
            (self.partial / "spec.json").write_text(json.dumps(self.spec_dict))
        self._next = 1 + max((int(r["part"][5:10]) for r in self.done.values()), default=-1)

    def write(self, items: Sequence[tuple[int, LayoutResult]]) -> None:
        """Write the rows of finished layouts ``(layout_id, result)``, then record them as done."""
        import pandas as pd

        frames = [_rows_frame(i, r) for i, r in items]
        frame = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=ROW_COLUMNS)
        name = f"part-{self._next:05d}.{self.fmt}"
        self._next += 1
        tmp = self.partial / (name + ".tmp")
        if self.fmt == "csv":
            frame.to_csv(tmp, index=False)
        else:
            frame.to_parquet(tmp, index=False)
        os.replace(tmp, self.partial / name)
        with open(self.partial / "done.jsonl", "a") as fh:
            for i, r in items:
                rec = {"layout_id": i, "part": name, **r.to_record()}
                self.done[i] = rec
                fh.write(json.dumps(rec) + "\n")
            fh.flush()
            os.fsync(fh.fileno())

    def finish(self) -> Path:
        """Concatenate the parts into the output file (layout order) and remove the partial folder."""
        parts = sorted({r["part"] for r in self.done.values()}, key=lambda p: min(i for i, r in self.done.items() if r["part"] == p))
        tmp = Path(str(self.path) + ".tmp")
        if self.fmt == "csv":
            with open(tmp, "w") as out:
                out.write(",".join(ROW_COLUMNS) + "\n")
                for p in parts:
                    with open(self.partial / p) as fh:
                        next(fh, None)
                        shutil.copyfileobj(fh, out)
        else:
            import pandas as pd

            frames = [pd.read_parquet(self.partial / p) for p in parts]
            frame = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=ROW_COLUMNS)
            frame.to_parquet(tmp, index=False)
        os.replace(tmp, self.path)
        shutil.rmtree(self.partial)
        return self.path


def _result_from_record(layout: Layout, rec: dict, ratios) -> LayoutResult:
    designs = []
    for d in rec.get("designs", []):
        states = tuple((frozenset(r), tuple(s), t, bool(off)) for r, s, t, off in d["states"])
        designs.append(Design(layout, tuple(tuple(c) for c in d["clutches"]), states, tuple(ratios)))
    return LayoutResult(
        layout, rec["n_candidates"], rec["counts"], rec["by_type"], rec["min_clutches_by_type"], [], designs
    )


# ---------------------------------------------------------------------------
# driver
# ---------------------------------------------------------------------------


def _chunks(items: Sequence, size: int) -> Iterator[list]:
    for i in range(0, len(items), size):
        yield list(items[i : i + size])


def run_enumeration(
    spec: EnumerationSpec,
    executor: Executor | None = None,
    progress: Callable[[int], None] | None = None,
    writer: ResultWriter | None = None,
    keep_rows: bool = True,
    design: DesignRequest | None = None,
    chunk_size: int | None = None,
) -> EnumerationResult:
    """Enumerate every unique layout of ``spec`` and classify all its states.

    Parameters
    ----------
    spec : EnumerationSpec
    executor : concurrent.futures.Executor, optional
        Where chunks of layouts run (:func:`classify_chunk`); e.g. a
        ``ProcessPoolExecutor(2)`` to use both cores.  None: in this process.
    progress : callable, optional
        Called with the number of layouts finished, as they finish.
    writer : ResultWriter, optional
        Streams the rows to a file (layouts already in it are skipped).
    keep_rows : bool
        Keep the useful-state rows in memory (for :meth:`EnumerationResult.to_frame`).
    design : DesignRequest, optional
        Also search each layout for designs (:class:`Design`).
    chunk_size : int, optional
        Layouts per task (default: about 8 tasks per worker).

    Returns
    -------
    EnumerationResult
        Deterministic: the same for any executor and any interruption/resume.
    """
    labelled = labelled_layouts(spec.n_pgs, spec.share, spec.links)
    layouts = sorted({canonical_layout(l) for l in labelled}, key=_listing_order)
    no_link = Layout(spec.n_pgs, *labelled_layouts(spec.n_pgs, spec.share, 0)[0].components) if labelled else None
    n_cand = len(clutch_candidates(no_link)) if no_link else 0
    results: list[LayoutResult | None] = [None] * len(layouts)
    todo = []
    for i, lay in enumerate(layouts):
        rec = writer.done.get(i) if writer else None
        if rec is not None and rec["layout"] == lay.label:
            results[i] = _result_from_record(lay, rec, spec.ratios)
        else:
            todo.append(i)
    if progress and len(todo) < len(layouts):
        progress(len(layouts) - len(todo))
    if chunk_size is None:
        workers = getattr(executor, "_max_workers", 1) if executor else 1
        chunk_size = max(1, min(16, len(todo) // (8 * workers) or 1))
    # contiguous chunks in layout order: the output file is in layout order
    # whatever the chunking (resume), and neighbours share a state table
    chunks = list(_chunks(todo, chunk_size))
    keep = keep_rows or writer is not None

    def handle(chunk: list[int], out: list[LayoutResult]) -> None:
        for i, r in zip(chunk, out):
            results[i] = r
        if writer is not None:
            writer.write(list(zip(chunk, out)))
        if not keep_rows:
            for r in out:
                r.rows = []
        if progress:
            progress(len(chunk))

    if executor is None:
        for chunk in chunks:
            handle(chunk, classify_chunk(spec, [layouts[i] for i in chunk], keep, design))
    else:
        futures = {executor.submit(classify_chunk, spec, [layouts[i] for i in c], keep, design): c for c in chunks}
        try:
            for fut in as_completed(futures):
                handle(futures[fut], fut.result())
        except BaseException:
            # interrupted (Ctrl-C, a failing chunk): drop the queued chunks so
            # the caller's executor can shut down after the running ones;
            # finished chunks are already in the writer's files.
            for fut in futures:
                fut.cancel()
            raise
    if writer is not None:
        writer.finish()
    return EnumerationResult(spec, len(labelled), layouts, results, n_cand)


def enumerate_frame(spec: EnumerationSpec | int, executor: Executor | None = None, **kwargs):
    """DataFrame API: one row per unique layout x useful state (see :data:`ROW_COLUMNS`).

    ``spec`` may be a number of PGs; ``kwargs`` then go to :func:`make_spec`.
    """
    if not isinstance(spec, EnumerationSpec):
        spec = make_spec(spec, **kwargs)
    return run_enumeration(spec, executor=executor).to_frame()


def find_designs(
    spec: EnumerationSpec | int,
    requirements,
    max_clutches: int = 3,
    executor: Executor | None = None,
    limit_per_layout: int = 5,
    engine_off: bool = False,
    **kwargs,
) -> list[Design]:
    """Layouts that reach every required mode type with at most ``max_clutches`` clutches in all.

    For each unique layout, the smallest sets of clutch candidates such that
    each requirement (a set of acceptable types, :func:`parse_requirements`)
    is met by engaging a subset: the smallest clutch set of a useful or
    redundant state of that type (with ``engine_off``, also the engine-off
    operating mode of a state).  Only the designs with the fewest clutches of
    each layout are returned (at most ``limit_per_layout``).  A clutch set
    that is not the smallest for its partition is not tried, so a design
    needing one is missed (none was found in the n <= 2 checks of the tests).

    Example: ``find_designs(2, "ev,input-split,fixed-gear", 3)``.
    """
    if not isinstance(spec, EnumerationSpec):
        spec = make_spec(spec, **kwargs)
    request = DesignRequest(parse_requirements(requirements), int(max_clutches), int(limit_per_layout), bool(engine_off))
    result = run_enumeration(spec, executor=executor, keep_rows=False, design=request)
    return result.designs()


def save_designs(designs: Sequence[Design], folder: str | Path) -> list[Path]:
    """Write each design as a topology YAML file (for ``hevpg modes`` and the DP)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    counts: Counter = Counter()
    for d in designs:
        base = d.layout.name + "_" + "_".join(candidate_name(c, d.layout.n_pgs) for c in d.clutches)
        counts[base] += 1
        name = base if counts[base] == 1 else f"{base}_{counts[base]}"
        topo = d.to_topology(name=name)
        header = "# design found by hevpg enumerate\n" + "".join(
            f"#   {'|'.join(TYPE_SHORT[t] for t in sorted(req))}: engage {'+'.join(s) or 'none'} -> "
            f"type {t} ({MODE_TYPE_NAMES[t]}){' with the engine off' if off else ''}\n"
            for req, s, t, off in d.states
        )
        path = folder / f"{name}.yaml"
        path.write_text(header + topo.to_yaml())
        paths.append(path)
    return paths
