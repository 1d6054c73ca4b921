"""Layouts of 1-3 planetary gears, their clutch candidates and reachable clutch states.

A layout puts the engine, MG1, MG2 and the output on nodes of ``n`` PGs, with
optional permanent links; two layouts are the same when relabelling the PGs
maps one onto the other (:func:`canonical_layout`).  A clutch state is a
closed partition of the nodes and ground (:func:`join`).  ``docs/enumeration.md``
(sections 1.1-1.4) states and justifies every definition: layouts, links,
clutch candidates (thesis eq. 3.10) and reachable states.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from functools import lru_cache
from itertools import combinations, permutations
from math import comb
from typing import Any

from hevpg_modes.errors import EnumerationError
from hevpg_modes.gears.state_keys import default_final_drive_text, ratio_pair
from hevpg_modes.gears.topology import Topology, make_topology

__all__ = [
    "ROLES",
    "SHARE_OPTIONS",
    "DEFAULT_RATIOS",
    "default_ratios",
    "node_short",
    "node_name",
    "Layout",
    "candidate_name",
    "join",
    "partition_text",
    "valid_link_sets",
    "labelled_layouts",
    "check_layout_options",
    "canonical_layout",
    "unique_layouts",
    "listing_order",
    "clutch_candidates",
    "candidate_count_formula",
    "reachable_states",
    "ratio_list",
]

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
    """``(R, S)`` teeth of the default ratios for ``n_pgs`` PGs (2.6, 2.63, 2.7, then 2.8, 2.9...).

    Parameters
    ----------
    n_pgs : int
        Number of planetary gears.
    """
    values = list(DEFAULT_RATIOS[:n_pgs]) + [Fraction(27 + p, 10) for p in range(1, n_pgs - 2)]
    return [ratio_pair(v) for v in values]


# ---------------------------------------------------------------------------
# nodes and layouts
# ---------------------------------------------------------------------------


def node_short(i: int) -> str:
    """Short name of node ``i``: ``S1``, ``R1``, ``C1``, ``S2``... (gear p has nodes 3p..3p+2).

    Parameters
    ----------
    i : int
        Node index: ``3p + r`` is role ``S, R, C`` (r = 0, 1, 2) of gear ``p`` (from 0).
    """
    return f"{ROLES[i % 3]}{i // 3 + 1}"


def node_name(i: int) -> str:
    """Topology node name of node ``i`` (``PG1.S``...; ``i`` as in :func:`node_short`).

    Parameters
    ----------
    i : int
        Node index.
    """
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
        final_drive: str | float | None = None,
        detached: Sequence[tuple[int, str]] = (),
    ) -> Topology:
        """The :class:`Topology` of this layout with the given clutch candidates.

        Parameters
        ----------
        clutches : sequence of (int, int)
            Clutch candidates, named as in :func:`candidate_name` (``S1-R2``, ``C1-gnd``);
            element ``3 n + 1 + j`` is the standalone shaft ``detached[j]``.
        ratios : sequence, optional
            Ring-to-sun ratio of each PG (default :func:`default_ratios`).
        name : str, optional
            Topology name (default :attr:`name`).
        final_drive : str or number, optional
            Final-drive ratio [-] (default: the bundled vehicle file's).
        detached : sequence of (int, str)
            Home node and name of each standalone shaft carrying that node's components (disconnect clutches).

        Returns
        -------
        Topology
        """
        final_drive = default_final_drive_text() if final_drive is None else final_drive
        ratios = ratio_list(ratios, self.n_pgs)
        n = self.n_pgs
        shaft_of = {home: 3 * n + 1 + j for j, (home, _) in enumerate(detached)}

        def topo_node(i: int) -> str:
            return "ground" if i == 3 * n else node_name(i) if i < 3 * n else detached[i - 3 * n - 1][1]
        def comp_node(node: int) -> str:
            return topo_node(shaft_of[node]) if node in shaft_of else node_name(node)
        def clutch_name(c) -> str:
            return f"{node_short(c[0])}-{detached[c[1] - 3 * n - 1][1]}" if c[1] > 3 * n else candidate_name(c, n)

        data: dict[str, Any] = {
            "name": name or self.name,
            "gears": [{"name": f"PG{p + 1}", "ring_to_sun": _ratio_value(ratios[p])} for p in range(n)],
            "components": {c: comp_node(getattr(self, c)) for c in ("engine", "mg1", "mg2", "output")},
            "links": [[node_name(a), node_name(b)] for a, b in self.links],
            "clutches": {clutch_name(c): [topo_node(c[0]), topo_node(c[1])] for c in clutches},
            "final_drive": final_drive,
        }
        if detached:
            data["shafts"] = [nm for _, nm in detached]
        return make_topology(data)


def _ratio_value(pair: tuple[int, int]):
    R, S = pair
    q = Fraction(R, S)
    if q.denominator == 1:
        return q.numerator
    as_float = float(q)
    return as_float if Fraction(repr(as_float)) == q else f"{q.numerator}/{q.denominator}"


def ratio_list(ratios: Sequence[Any] | None, n: int) -> list[tuple[int, int]]:
    """Ring-to-sun ratios of ``n`` PGs as ``(R, S)`` teeth pairs; EnumerationError unless 1 or ``n`` are given.

    Parameters
    ----------
    ratios : sequence or None
        One ratio for every PG or one per PG: numbers, exact strings (``"263/100"``)
        or ``(R, S)`` pairs [-].  None: :func:`default_ratios`.
    n : int
        Number of planetary gears.

    Returns
    -------
    list of (int, int)
    """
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
    """``S1-R2`` for a node-node clutch, ``C1-gnd`` for a brake.

    Parameters
    ----------
    candidate : (int, int)
        The two nodes the clutch joins (ground = ``3 n_pgs``).
    n_pgs : int
        Number of planetary gears.
    """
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

    Parameters
    ----------
    labels : sequence of int
        The closed partition before the join.
    a, b : int
        The elements joined (a node, or ``3 n`` for ground: a brake).
    n_pgs : int
        Number of planetary gears.

    Returns
    -------
    tuple of int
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
    """Readable partition: ``{S1,R2} {C1,gnd}`` (singleton nodes omitted).

    Parameters
    ----------
    labels : sequence of int
        Closed partition (see :func:`join`).
    n_pgs : int
        Number of planetary gears.
    """
    blocks: dict[int, list[str]] = {}
    for i, lab in enumerate(labels):
        blocks.setdefault(lab, []).append("gnd" if i == 3 * n_pgs else node_short(i))
    shown = [b for b in blocks.values() if len(b) > 1]
    return " ".join("{" + ",".join(b) + "}" for b in shown) or "(none)"


def shaft_groups(links: Sequence[tuple[int, int]], n_pgs: int) -> list[tuple[int, ...]]:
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

    Parameters
    ----------
    n_pgs : int
        Number of planetary gears.
    n_links : int
        Number of permanent links.

    Returns
    -------
    list of tuple of (int, int)
    """
    if n_links == 0:
        return [()]
    pairs = [(a, b) for a, b in combinations(range(3 * n_pgs), 2) if a // 3 != b // 3]
    out = []
    for subset in combinations(pairs, n_links):
        shafts = shaft_groups(subset, n_pgs)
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

    Parameters
    ----------
    n_pgs, links : int
        Number of planetary gears; exactly this many permanent links between them.
    share : str
        ``"none"``, ``"mg2"`` (MG2 on the output node) or ``"either"`` (MG1 or MG2 on it).

    Returns
    -------
    list of Layout
    """
    check_layout_options(n_pgs, share, links)
    out = []
    for link_set in valid_link_sets(n_pgs, links):
        shafts = [s[0] for s in shaft_groups(link_set, n_pgs)]
        for out_node, e, m1 in permutations(shafts, 3):
            if share == "none":
                for m2 in shafts:
                    if m2 not in (out_node, e, m1):
                        out.append(Layout(n_pgs, out_node, e, m1, m2, link_set))
            else:
                out.append(Layout(n_pgs, out_node, e, m1, out_node, link_set))
                if share == "either":
                    out.append(Layout(n_pgs, out_node, e, out_node, m1, link_set))
    return sorted(out, key=layout_encoding)


def check_layout_options(n_pgs: int, share: str, links: int) -> None:
    """Raise EnumerationError for options that give no layout (out of range, or too few shafts).

    Parameters
    ----------
    n_pgs, links : int
        Number of planetary gears; exactly this many permanent links between them.
    share : str
        ``"none"``, ``"mg2"`` (MG2 on the output node) or ``"either"`` (MG1 or MG2 on it).
    """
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


def relabel_layout(layout: Layout, pg_perm: Sequence[int]) -> Layout:
    """The layout with gear ``p`` renamed ``pg_perm[p]`` (roles kept)."""
    comps, links = _image(layout, _shaft_of(layout), pg_perm)
    return Layout(layout.n_pgs, comps[0], comps[1], comps[2], comps[3], links)


def _shaft_of(layout: Layout) -> dict[int, tuple[int, ...]]:
    """Node -> the nodes of its shaft (the permanent links joined)."""
    return {i: shaft for shaft in shaft_groups(layout.links, layout.n_pgs) for i in shaft}


def _image(layout: Layout, shaft_of: dict[int, tuple[int, ...]], pg_perm: Sequence[int]) -> tuple[tuple, tuple]:
    """(components, links) of the relabelled layout: a relabelling maps each shaft onto a shaft, and a component
    sits on its shaft's first (smallest) node, so the shafts are found once for every relabelling."""
    node = [3 * pg_perm[i // 3] + i % 3 for i in range(3 * layout.n_pgs)]
    comps = tuple(min(node[j] for j in shaft_of[i]) for i in layout.components)
    links = tuple(sorted((min(node[a], node[b]), max(node[a], node[b])) for a, b in layout.links))
    return comps, links


def layout_encoding(layout: Layout) -> tuple:
    return (layout.components, layout.links)


def canonical_layout(layout: Layout) -> Layout:
    """Representative of the layout's class: the smallest encoding over all PG relabellings.

    Node roles are kept, so the only symmetries are the ``n!`` permutations
    of the PGs; the smallest ``(output, engine, mg1, mg2, links)`` tuple over
    them is a canonical form (it puts the output on PG1).

    Parameters
    ----------
    layout : Layout
    """
    shaft_of = _shaft_of(layout)
    # The smallest (components, links): the order of layout_encoding.
    comps, links = min(_image(layout, shaft_of, p) for p in permutations(range(layout.n_pgs)))
    return Layout(layout.n_pgs, comps[0], comps[1], comps[2], comps[3], links)


def unique_layouts(n_pgs: int, share: str = "none", links: int = 0) -> list[Layout]:
    """One canonical representative per class of layouts equal up to PG relabelling.

    Sorted by :func:`listing_order`: the order of ``layout_id`` in every result.

    Parameters
    ----------
    n_pgs, links : int
        Number of planetary gears; exactly this many permanent links between them.
    share : str
        ``"none"``, ``"mg2"`` (MG2 on the output node) or ``"either"`` (MG1 or MG2 on it).

    Returns
    -------
    list of Layout
    """
    return list(_unique_layouts(n_pgs, share, links))


@lru_cache(maxsize=16)
def _unique_layouts(n_pgs: int, share: str, links: int) -> tuple[Layout, ...]:
    # Kept: the 3-PG two-link listing takes about 45 s, and one screening asks for it up to three times.
    reps = {canonical_layout(l) for l in labelled_layouts(n_pgs, share, links)}
    return tuple(sorted(reps, key=listing_order))


def listing_order(layout: Layout) -> tuple:
    """Sort key of the layout listing: link set, then the nodes of (output, engine, mg1, mg2).

    Parameters
    ----------
    layout : Layout
    """
    # grouped by link set, then by output node: layouts in a row share a state table
    return (layout.links, layout.components)


def clutch_candidates(layout: Layout) -> tuple[tuple[int, int], ...]:
    """Distinct clutch candidates of a layout (node pairs, then brakes; ground = ``3n``).

    Every node-node and node-ground pair is tried; one is dropped when it
    adds nothing to the permanent links, when its closed partition equals
    that of a candidate kept before it (the in-gear lock-ups are tried first,
    sun-ring before sun-carrier and ring-carrier, so each PG keeps ``S-R``),
    or when it is the brake on the output's shaft (the vehicle is then locked).

    Parameters
    ----------
    layout : Layout

    Returns
    -------
    tuple of (int, int)
        The two elements each candidate joins.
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
    """Clutch candidates without links, thesis eq. 3.10: ``C(3n, 2) + 3n - 2n - 1`` (3, 16, 38 for n = 1, 2, 3).

    Parameters
    ----------
    n_pgs : int
        Number of planetary gears.
    """
    return comb(3 * n_pgs, 2) + 3 * n_pgs - 2 * n_pgs - 1


def reachable_states(
    base: tuple[int, ...], candidates: Sequence[tuple[int, int]], n_pgs: int, max_clutches: int | None = None
) -> list[tuple[tuple[int, ...], tuple[int, ...]]]:
    """Every closed partition reachable from subsets of ``candidates``.

    Level k extends each level-(k-1) state by the candidates after its last
    one.  That finds the right set: removing the last clutch of the first
    smallest set of a partition leaves the first smallest set of its
    sub-partition (a smaller or earlier set there, plus the removed clutch,
    would give the partition with a smaller or earlier set).

    Parameters
    ----------
    base : tuple of int
        Closed partition of the permanent links (:meth:`Layout.base_labels`).
    candidates : sequence of (int, int)
        Clutch candidates (:func:`clutch_candidates`).
    n_pgs : int
        Number of planetary gears.
    max_clutches : int, optional
        Stop after states of this many clutches (None: every state).

    Returns
    -------
    list of (tuple of int, tuple of int)
        ``(labels, clutches)`` sorted by number of clutches then clutch indices;
        ``clutches`` (indices into ``candidates``) is the lexicographically first
        of the smallest clutch sets giving the partition.
    """
    seen: dict[tuple[int, ...], tuple[int, ...]] = {base: ()}
    level = [base]
    out: list[tuple[tuple[int, ...], tuple[int, ...]]] = [(base, ())]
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

