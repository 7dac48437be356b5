"""Two-dimensional multi-element wing sections: NACA elements stacked with set slot gaps and overlaps, and the
outlines round their slots (floor frame: x forward, z up, metres).

Split out of :mod:`cfdsetup.democar` (which extrudes these outlines into the demo car's wings and slot refinement
zones) so that the car module has room for its parts; ``benchmarks/wing2d.py`` reads the same sections.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from manifold3d import CrossSection, JoinType

from .airfoils import naca4_polygon

SECTION_POINTS = 40  #: points per airfoil surface (cosine spaced)


@dataclass(frozen=True, slots=True, kw_only=True)
class Element:
    """One wing element: NACA section, chord [m], incidence [deg] (trailing edge up: downforce)."""

    naca: str
    chord_m: float
    incidence_deg: float


@dataclass(frozen=True, slots=True, kw_only=True)
class WingDesign:
    """A multi-element inverted wing in the floor frame (x forward, z up from the ride-height line).

    Each flap's leading edge sits ``overlap_m`` ahead of the previous element's trailing edge (along
    that element's chord) and high enough that the slot (the closest approach of the two sections)
    is ``gap_m``.
    """

    elements: tuple[Element, ...]
    le_x_m: float  #: main element leading edge (most forward point of the wing)
    bottom_z_m: float  #: lowest point of the main element (floor frame)
    gap_m: float  #: slot gap [m]
    overlap_m: float  #: slot overlap [m]
    half_span_m: float  #: elements' half span (they reach into the endplates)
    flap_inner_y_m: float  #: flaps run from here to the tip (0: full span)
    endplate_y_m: float  #: endplates' inner face
    endplate_t_m: float
    endplate_margin_m: float  #: endplate outline: the elements' convex hull grown by this
    endplate_bottom_z_m: float | None  #: None: the hull's bottom
    endplate_top_z_m: float | None = None  #: the endplate's outline clipped at this height (None: the hull's top)



def _section(el: Element, le: np.ndarray) -> np.ndarray:
    """Element outline in the (x, z) plane, counter-clockwise: inverted (suction side down), chord
    running rearward from the leading edge *le*, trailing edge raised by the incidence."""
    p = naca4_polygon(el.naca, SECTION_POINTS) * el.chord_m
    x, z = -p[:, 0], -p[:, 1]  # two reflections: orientation kept
    a = math.radians(el.incidence_deg)
    return np.stack([le[0] + x * math.cos(a) + z * math.sin(a), le[1] - x * math.sin(a) + z * math.cos(a)], axis=1)


def _seg_dist(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points *p* (n, 2) to every segment a[i]-b[i] (m, 2): shape (n, m)."""
    ab = b - a
    t = np.clip(((p[:, None, :] - a[None]) * ab[None]).sum(-1) / (ab * ab).sum(-1)[None], 0.0, 1.0)
    return np.linalg.norm(p[:, None, :] - (a[None] + t[..., None] * ab[None]), axis=-1)


def polygon_distance(p: np.ndarray, q: np.ndarray) -> float:
    """Smallest distance between two closed polygon outlines (no containment test) [m]."""
    pa, pb = p, np.roll(p, -1, axis=0)
    qa, qb = q, np.roll(q, -1, axis=0)
    return float(min(_seg_dist(p, qa, qb).min(), _seg_dist(q, pa, pb).min()))


def wing_sections(w: WingDesign) -> list[np.ndarray]:
    """The wing's element outlines (x, z) [m] in the floor frame, main element first (fresh copies)."""
    return [s.copy() for s in _wing_sections(w)]


@functools.lru_cache(maxsize=8)
def _wing_sections(w: WingDesign) -> tuple[np.ndarray, ...]:
    """:func:`wing_sections`, cached per design (read-only): the bisections take ~0.1 s a wing, and the wing
    solids and the slot zones both need them."""
    main = _section(w.elements[0], np.zeros(2))
    main = main + np.array([w.le_x_m - main[:, 0].max(), w.bottom_z_m - main[:, 1].min()])
    out = [main]
    for prev_el, el in zip(w.elements[:-1], w.elements[1:], strict=True):
        prev = out[-1]
        a = math.radians(prev_el.incidence_deg)
        d = np.array([-math.cos(a), math.sin(a)])  # previous chord, rearward
        n = np.array([math.sin(a), math.cos(a)])  # its upward normal (the pressure side of an inverted wing)
        te = 0.5 * (prev[0] + prev[-1])  # the outline starts and ends at the trailing edge
        base = te - w.overlap_m * d
        lo, hi = 0.0, 0.3
        for _ in range(60):  # bisection on the height that gives the requested slot gap
            mid = 0.5 * (lo + hi)
            cand = _section(el, base + mid * n)
            if polygon_distance(cand, prev) < w.gap_m:
                lo = mid
            else:
                hi = mid
        out.append(_section(el, base + hi * n))
    return tuple(frozen_array(a) for a in out)


#: slot refinement zones: the slot's neighbourhood is the parts of the two sections within this many slot
#: gaps of each other, grown by SLOT_ZONE_MARGIN_M (a 12 mm slot: ~45 x 30 mm round the throat, the
#: channel's entry above the element ahead and its exit under the flap)
SLOT_ZONE_REACH_GAPS = 2.0
SLOT_ZONE_MARGIN_M = 0.003


def _densify(poly: np.ndarray, step_m: float) -> np.ndarray:
    """A closed outline with extra points on every edge so that none is longer than *step_m*."""
    a, b = poly, np.roll(poly, -1, axis=0)
    pts = []
    for p0, p1 in zip(a, b, strict=True):
        n = max(1, int(math.ceil(float(np.linalg.norm(p1 - p0)) / step_m)))
        t = np.arange(n)[:, None] / n
        pts.append(p0 + t * (p1 - p0))
    return np.concatenate(pts)


def slot_outlines(w: WingDesign) -> list[np.ndarray]:
    """Closed (x, z) outlines round each slot of *w* (between element i and i + 1), floor frame [m].

    Each is the convex hull of the two sections' points that lie within SLOT_ZONE_REACH_GAPS slot gaps
    of the other section, grown by SLOT_ZONE_MARGIN_M: the trailing edge of the element ahead, the
    leading edge of the flap and the channel between them.
    """
    secs = wing_sections(w)
    reach = SLOT_ZONE_REACH_GAPS * w.gap_m
    out = []
    for prev, nxt in zip(secs[:-1], secs[1:], strict=True):
        dp, dn = _densify(prev, 0.001), _densify(nxt, 0.001)
        near_p = dp[_seg_dist(dp, nxt, np.roll(nxt, -1, axis=0)).min(axis=1) <= reach]
        near_n = dn[_seg_dist(dn, prev, np.roll(prev, -1, axis=0)).min(axis=1) <= reach]
        hull = (CrossSection.hull_points(np.concatenate([near_p, near_n])).offset(SLOT_ZONE_MARGIN_M, JoinType.Round, 2.0, 8)
                .simplify(2e-4))  # no near-coincident points: sliver facets once posed and written
        out.append(np.asarray(hull.to_polygons()[0], dtype=np.float64))
    return out


def frozen_array(a: np.ndarray) -> np.ndarray:
    """A read-only copy of *a* (for cached geometry every caller shares)."""
    a = np.array(a)
    a.flags.writeable = False
    return a
