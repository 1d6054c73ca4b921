"""What a design of a screened space is: the space's spec, a design (layout and clutch set), its class, the space.

A **design** is an enumerated layout plus a set of at most ``K`` of its
clutch candidates (with ``disconnects``, also the disconnect clutches of
:func:`disconnect_candidates`); designs with the same column-space keys of
their useful states form one **design class**.  How the designs are found
and grouped is :mod:`hevpg_modes.design.screening.space`, which also
exports every name of this module and builds a :class:`ScreenSpec` from
command-line options (``make_screen_spec``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import TYPE_CHECKING

from hevpg_modes.errors import EnumerationError
from hevpg_modes.layouts.enumeration import EnumerationSpec
from hevpg_modes.layouts.layout import Layout, candidate_name, node_short, unique_layouts

if TYPE_CHECKING:  # the type only
    from hevpg_modes.gears.topology import Topology

__all__ = ["RATIO_ORDERS", "disconnect_shafts", "disconnect_candidates", "element_name", "ScreenSpec",
           "space_part", "DesignRecord", "DesignClass", "DesignSpace"]

#: ``--ratio-orders`` values: each layout in its canonical gear order, or in every order.
RATIO_ORDERS = ("canonical", "all")


# --- disconnect clutches (a component on its own shaft, joined to its node by a clutch)


def disconnect_shafts(layout: Layout) -> tuple[tuple[int, str], ...]:
    """The standalone shafts a disconnect clutch can put components on.

    One per node carrying components (output, engine, mg1, mg2 order): every
    component of that node moves to the shaft together (with MG2 on the
    output, output and MG2 share it, as in the thesis's 1PG-1).  Shaft ``j``
    is element ``3 n + 1 + j`` of a partition (after ground, ``3 n``).

    Parameters
    ----------
    layout : Layout

    Returns
    -------
    tuple of (int, str)
        Home node and shaft name (``OUT``, ``ENG``, ``MG1``, ``MG2``: its first component).
    """
    names = ("OUT", "ENG", "MG1", "MG2")
    out, seen = [], set()
    for node, nm in zip(layout.components, names):
        if node not in seen:
            seen.add(node)
            out.append((node, nm))
    return tuple(out)


def disconnect_candidates(layout: Layout) -> tuple[tuple[int, int], ...]:
    """Clutches the disconnect option adds to :func:`clutch_candidates`.

    The disconnect clutch of each shaft of :func:`disconnect_shafts` (home
    node, shaft element), then the brake on the output's home node, which
    :func:`clutch_candidates` drops (it would hold the vehicle) but which is
    a real brake once the output is disconnected from that node.

    Parameters
    ----------
    layout : Layout

    Returns
    -------
    tuple of (int, int)
    """
    n = layout.n_pgs
    shafts = disconnect_shafts(layout)
    out = [(home, 3 * n + 1 + j) for j, (home, _) in enumerate(shafts)]
    base = layout.base_labels()
    home_out = min(i for i in range(3 * n) if base[i] == base[layout.output])
    out.append((home_out, 3 * n))
    return tuple(out)


def element_name(candidate: tuple[int, int], n_pgs: int, shafts: Sequence[tuple[int, str]] = ()) -> str:
    """:func:`candidate_name`, and ``R1-OUT`` for a disconnect clutch to shaft ``OUT``.

    Parameters
    ----------
    candidate : (int, int)
    n_pgs : int
    shafts : sequence of (int, str)
        :func:`disconnect_shafts` of the layout.

    Returns
    -------
    str
    """
    a, b = candidate
    if b > 3 * n_pgs:
        return f"{node_short(a)}-{shafts[b - 3 * n_pgs - 1][1]}"
    return candidate_name(candidate, n_pgs)


@dataclass(frozen=True)
class ScreenSpec:
    """What to screen (hashable and picklable).

    Attributes
    ----------
    enumeration : EnumerationSpec
        Gear count, component placement option, links, ratios, dof bound.
    max_clutches : int
        At most this many clutches per design.
    disconnects : bool
        Also offer disconnect clutches (a component on its own shaft).
    reach : tuple of frozenset of int
        Keep only designs whose modes reach every requirement (empty: all).
    layouts : tuple of int
        Only these positions in :func:`~hevpg_modes.layouts.layout.unique_layouts` (empty: all).
    ratio_orders : {"canonical", "all"}
        ``canonical``: each layout once, its gears in the canonical order
        carrying the ratios in the given order; ``all``: also every other
        assignment of the (unequal) ratios to its gears
        (:func:`~hevpg_modes.layouts.identity.gear_orders`; docs/screening.md §1).
    """

    enumeration: EnumerationSpec
    max_clutches: int = 3
    disconnects: bool = False
    reach: tuple = ()
    layouts: tuple = ()
    ratio_orders: str = "canonical"

    def __post_init__(self) -> None:
        if self.ratio_orders not in RATIO_ORDERS:
            raise EnumerationError(f"--ratio-orders must be one of {', '.join(RATIO_ORDERS)}, "
                                   f"got {self.ratio_orders!r}")


    @property
    def n_pgs(self) -> int:
        """Number of planetary gears."""
        return self.enumeration.n_pgs


def space_part(spec: ScreenSpec, index: int, count: int) -> tuple[ScreenSpec, int]:
    """Part ``index`` of ``count`` of a space: every ``count``-th of its layouts, from the ``index``-th.

    The parts split the layouts (each with all its clutch sets and gear
    orders) round robin, so that they are about equally large; together
    they are the space, and no design is in two parts (a design class can
    be: :mod:`hevpg_modes.io.outputs.merge` counts it once).

    Parameters
    ----------
    spec : ScreenSpec
        The whole space (its ``layouts``, if any, are what is split).
    index : int
        1 to ``count``.
    count : int
        Number of parts (at most the number of layouts).

    Returns
    -------
    part : ScreenSpec
        ``spec`` with ``layouts`` set to the part's positions.
    n_layouts : int
        Layouts of the whole space (before gear orders).

    Raises
    ------
    EnumerationError
        ``index`` not in 1..``count``, or more parts than layouts.
    """
    e = spec.enumeration
    positions = spec.layouts or tuple(range(len(unique_layouts(e.n_pgs, e.share, e.links))))
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise EnumerationError(f"--part I/N: N must be a whole number >= 1, got {count!r}")
    if isinstance(index, bool) or not isinstance(index, int) or not 1 <= index <= count:
        raise EnumerationError(f"--part I/N: I must be a whole number from 1 to {count}, got {index!r}")
    if count > len(positions):
        raise EnumerationError(f"--part {index}/{count}: the space has {len(positions)} layouts, so at most "
                               f"{len(positions)} parts")
    return replace(spec, layouts=tuple(positions[index - 1::count])), len(positions)


@lru_cache(maxsize=65536)
def _layout_label(layout: Layout) -> str:
    # The names of a part's million classes and their members are written for its CSV: the few thousand
    # layouts and clutch candidates are named once each.
    return layout.label


@lru_cache(maxsize=1 << 20)
def _clutch_name(layout: Layout, candidate: tuple[int, int]) -> str:
    return element_name(candidate, layout.n_pgs, disconnect_shafts(layout))


@dataclass(frozen=True, slots=True)
class DesignRecord:
    """One design: a layout and a clutch set.

    Attributes
    ----------
    layout : Layout
    clutches : tuple of (int, int)
        Clutches (partition elements: nodes, ground ``3n``, shafts ``3n+1+j``).
    detached : tuple of int
        Home nodes whose components sit on a standalone shaft.
    idle_gears : int
        Gears that constrain the component speeds in none of its useful states.
    """

    layout: Layout
    clutches: tuple
    detached: tuple
    idle_gears: int

    @property
    def name(self) -> str:
        """``e=C1 mg1=S1 mg2=R1 out=R1 | S1-R1+C1-gnd``."""
        cl = "+".join(_clutch_name(self.layout, c) for c in self.clutches) or "no clutch"
        return f"{_layout_label(self.layout)} | {cl}"

    def to_topology(self, ratios: Sequence | None = None, name: str | None = None,
                    final_drive: str | float | None = None) -> Topology:
        """The :class:`~hevpg_modes.gears.topology.Topology` of this design.

        Parameters
        ----------
        ratios : sequence, optional
            Ring-to-sun ratios (default: the layout's defaults).
        name : str, optional
        final_drive : str or number, optional
            Final-drive ratio [-] (default: the bundled vehicle file's).

        Returns
        -------
        Topology
        """
        n = self.layout.n_pgs
        shafts = disconnect_shafts(self.layout)
        used = [j for j, (home, _) in enumerate(shafts) if home in self.detached]
        new = {3 * n + 1 + j: 3 * n + 1 + p for p, j in enumerate(used)}
        clutches = [(a, new.get(b, b)) for a, b in self.clutches]
        return self.layout.to_topology(clutches, ratios, name=name, final_drive=final_drive,
                                       detached=[shafts[j] for j in used])


@dataclass(slots=True)
class DesignClass:
    """Designs with one set of useful-state kinematics (one DP result).

    Attributes
    ----------
    keys : tuple
        Sorted column-space keys of the useful states.
    members : list of DesignRecord
        Sorted: fewest clutches, then fewest effective gears, then name.
    mode_types : frozenset of int
        Mode types of its operating modes (engine on and off).
    """

    keys: tuple
    members: list[DesignRecord] = field(default_factory=list)
    mode_types: frozenset = frozenset()

    @property
    def representative(self) -> DesignRecord:
        """The first member."""
        return self.members[0]


@dataclass
class DesignSpace:
    """Every design of a spec, grouped into classes.

    Attributes
    ----------
    spec : ScreenSpec
    n_designs : int
    classes : list of DesignClass
        Designs with at least one useful state.
    empty : list of DesignRecord
        Designs with no useful state (no operating mode at all).
    """

    spec: ScreenSpec
    n_designs: int
    classes: list[DesignClass]
    empty: list[DesignRecord]

    def distinct_keys(self) -> list:
        """Column-space keys of every class, each once, sorted."""
        return sorted({k for c in self.classes for k in c.keys})
