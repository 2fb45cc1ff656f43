"""Planar convex object profiles made of straight edges and circular arcs.

One description serves both plant backends (docs/design.md §2): the rolling backend queries it
directly (signed distance, outward normal, curvature at the contact), the hydroelastic backend
extrudes it (Box, Cylinder or a Convex prism). Profiles are expressed in the object frame {O}, whose
origin is the centre of mass of the (uniform) lamina; the boundary runs counter-clockwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .jit import njit


@dataclass(frozen=True)
class Line:
    """Straight edge from p0 to p1 (the interior lies to the left)."""

    p0: tuple[float, float]
    p1: tuple[float, float]

    def closest(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, bool]:
        """(nearest point, outward normal, curvature, whether the point is an end point)."""
        a, b = np.asarray(self.p0), np.asarray(self.p1)
        e = b - a
        s_raw = np.dot(p - a, e) / np.dot(e, e)
        s = min(max(s_raw, 0.0), 1.0)
        n = np.array([e[1], -e[0]]) / np.linalg.norm(e)  # outward: right of the direction
        return a + s * e, n, 0.0, s != s_raw

    def sample(self, n: int) -> np.ndarray:
        t = np.linspace(0.0, 1.0, n, endpoint=False)[:, None]
        return np.asarray(self.p0) + t * (np.asarray(self.p1) - np.asarray(self.p0))

    def shifted(self, d: np.ndarray) -> Line:
        return Line(tuple(np.asarray(self.p0) + d), tuple(np.asarray(self.p1) + d))

    def cross_y(self, y: float) -> list[float]:
        (x0, y0), (x1, y1) = self.p0, self.p1
        if (y0 - y) * (y1 - y) > 0 or y0 == y1:
            return [x0, x1] if y0 == y1 == y else []
        return [x0 + (y - y0) / (y1 - y0) * (x1 - x0)]


@dataclass(frozen=True)
class Arc:
    """Circular arc, counter-clockwise from angle a0 to a1 (rad), bulging outward."""

    center: tuple[float, float]
    radius: float
    a0: float
    a1: float

    def _point(self, a: float) -> np.ndarray:
        return np.asarray(self.center) + self.radius * np.array([np.cos(a), np.sin(a)])

    def closest(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, bool]:
        """(nearest point, outward normal, curvature, whether the point is an end point)."""
        c = np.asarray(self.center)
        v = p - c
        a = np.arctan2(v[1], v[0])
        # Bring a into [a0, a0 + 2π).
        a = self.a0 + np.mod(a - self.a0, 2 * np.pi)
        end = bool(a > self.a1)
        if end:  # outside the arc's span: nearest end point
            d0 = np.linalg.norm(p - self._point(self.a0))
            d1 = np.linalg.norm(p - self._point(self.a1))
            a = self.a0 if d0 < d1 else self.a1
        n = np.array([np.cos(a), np.sin(a)])
        return c + self.radius * n, n, 1.0 / self.radius, end

    def sample(self, n: int) -> np.ndarray:
        a = np.linspace(self.a0, self.a1, n, endpoint=False)
        return np.asarray(self.center) + self.radius * np.stack([np.cos(a), np.sin(a)], 1)

    def shifted(self, d: np.ndarray) -> Arc:
        return Arc(tuple(np.asarray(self.center) + d), self.radius, self.a0, self.a1)

    def cross_y(self, y: float) -> list[float]:
        cx, cy = self.center
        h = y - cy
        if abs(h) > self.radius:
            return []
        out = []
        for x in (cx + np.sqrt(self.radius**2 - h * h), cx - np.sqrt(self.radius**2 - h * h)):
            a = np.arctan2(h, x - cx)
            if self.a0 + np.mod(a - self.a0, 2 * np.pi) <= self.a1 + 1e-12:
                out.append(x)
        return out


@dataclass(frozen=True)
class ContactQuery:
    """The boundary point nearest to a query point.

    Attributes:
        distance: signed distance from the query point to the boundary (negative inside), m.
        point: the nearest boundary point, in the profile's frame.
        normal: outward unit normal there (the paper's inward n_c is its negative).
        curvature: 1/radius of the edge there (0 on straight edges), 1/m.
        edge: index of the edge.
    """

    distance: float
    point: np.ndarray
    normal: np.ndarray
    curvature: float
    edge: int


class Profile:
    """A convex planar profile, counter-clockwise, with its centroid at the origin.

    Build one with the factories below (`rectangle`, `trapezoid`, `half_disk`, `disk`,
    `polygon`); they centre the profile on its centroid.
    """

    ARC_SAMPLES = 2048

    def __init__(self, edges: list[Line | Arc], center: bool = True):
        if not edges:
            raise ValueError("a profile needs at least one edge")
        self.edges = list(edges)
        if center:
            c = self._moments()[1]
            self.edges = [e.shifted(-c) for e in self.edges]
        self.area, self.centroid, self.polar_moment = self._moments()

    def _dense(self) -> np.ndarray:
        pts = [
            e.sample(self.ARC_SAMPLES if isinstance(e, Arc) else 1) for e in self.edges
        ]
        return np.vstack(pts)

    def _moments(self) -> tuple[float, np.ndarray, float]:
        """Area, centroid and polar second moment about the centroid (per unit density)."""
        P = self._dense()
        x, y = P[:, 0], P[:, 1]
        xn, yn = np.roll(x, -1), np.roll(y, -1)
        cr = x * yn - xn * y
        A = cr.sum() / 2
        if A <= 0:
            raise ValueError("a profile's boundary must run counter-clockwise and enclose area")
        cx = ((x + xn) * cr).sum() / (6 * A)
        cy = ((y + yn) * cr).sum() / (6 * A)
        Jxx = ((y * y + y * yn + yn * yn) * cr).sum() / 12
        Jyy = ((x * x + x * xn + xn * xn) * cr).sum() / 12
        J = Jxx + Jyy - A * (cx * cx + cy * cy)
        return float(A), np.array([cx, cy]), float(J)

    def polygon(self, arc_segments: int = 64) -> np.ndarray:
        """Counter-clockwise vertices (N, 2) approximating the boundary (for extrusion)."""
        pts = []
        for e in self.edges:
            if isinstance(e, Arc):
                n = max(2, int(np.ceil(arc_segments * (e.a1 - e.a0) / (2 * np.pi))))
                pts.append(e.sample(n))
            else:
                pts.append(np.asarray([e.p0]))
        return np.vstack(pts)

    def query(self, p) -> ContactQuery:
        """Nearest boundary point to p (profile frame) with signed distance and normal."""
        p = np.asarray(p, dtype=float)
        best = None
        for i, e in enumerate(self.edges):
            c, n, k, end = e.closest(p)
            d = float(np.linalg.norm(p - c))
            if best is None or d < best[0] - 1e-15:
                best = (d, c, n, k, i, end)
        d, c, n, k, i, end = best
        v = p - c
        if end and d > 0:
            # The nearest point is a vertex: p is outside (inside a convex profile the nearest
            # point lies on a smooth part of an edge), and the normal is the direction to p.
            return ContactQuery(d, c, v / d, 0.0, i)
        return ContactQuery(d if float(v @ n) >= 0 else -d, c, n, k, i)

    def side_point(self, y: float, side: int) -> np.ndarray:
        """The boundary point at height y on the left (side=-1) or right (side=+1)."""
        xs = [x for e in self.edges for x in e.cross_y(y)]
        if not xs:
            ymin, ymax = self.polygon()[:, 1].min(), self.polygon()[:, 1].max()
            raise ValueError(
                f"height {y * 1e3:.2f} mm misses the object (its extent is "
                f"{ymin * 1e3:.2f}..{ymax * 1e3:.2f} mm about its centre of mass)"
            )
        return np.array([max(xs) if side > 0 else min(xs), y])

    def fast(self) -> FastProfile:
        """The same query with plain floats (FastProfile), built once per profile."""
        if getattr(self, "_fast", None) is None:
            self._fast = FastProfile(self)
        return self._fast

    @property
    def extent(self) -> tuple[np.ndarray, np.ndarray]:
        P = self.polygon(256)
        return P.min(0), P.max(0)


class NearestPoint(NamedTuple):
    """A FastProfile query's answer (floats, profile frame).

    Attributes:
        d: signed distance from the query point to the boundary (negative inside), m.
        cx, cy: the nearest boundary point.
        nx, ny: the outward unit normal there (at a vertex: the direction to the point).
        rho: the boundary's radius of curvature there: inf on a straight edge, 0 at a vertex.
    """

    d: float
    cx: float
    cy: float
    nx: float
    ny: float
    rho: float


_INF = math.inf


class FastProfile:
    """Profile.query with plain floats: the same nearest-point query as Profile.query, compiled
    (`nearest_point`, numba) for the rolling plant's derivative kernel. Profile.query works on
    numpy arrays and takes ~50 µs; this takes well under 1 µs inside the kernel. A test checks
    that the two agree. Build it with Profile.fast().

    Attributes:
        lines: (n, 7) array, per straight edge from a to a + e: ax, ay, ex, ey, 1/|e|², and the
            outward normal nx, ny.
        arcs: (m, 5) array, per arc: centre cx, cy, radius R, angles a0 < a1 (counter-clockwise).
    """

    def __init__(self, profile: Profile):
        lines, arcs = [], []
        for e in profile.edges:
            if isinstance(e, Line):
                ax, ay = float(e.p0[0]), float(e.p0[1])
                ex, ey = float(e.p1[0]) - ax, float(e.p1[1]) - ay
                le = math.hypot(ex, ey)
                # Outward normal: to the right of the direction (the interior lies left).
                lines.append((ax, ay, ex, ey, 1.0 / (le * le), ey / le, -ex / le))
            elif isinstance(e, Arc):
                arcs.append((float(e.center[0]), float(e.center[1]), float(e.radius),
                             float(e.a0), float(e.a1)))
            else:  # pragma: no cover
                raise TypeError(f"unknown edge type {type(e).__name__}")
        self.lines = np.array(lines, dtype=float).reshape(-1, 7)
        self.arcs = np.array(arcs, dtype=float).reshape(-1, 5)

    def query(self, px: float, py: float) -> NearestPoint:
        """The boundary point nearest to (px, py) (see nearest_point)."""
        return NearestPoint(*nearest_point(self.lines, self.arcs, float(px), float(py)))


@njit
def nearest_point(lines, arcs, px: float, py: float):
    """FastProfile's query: (d, cx, cy, nx, ny, rho) of NearestPoint for the point (px, py).
    The nearest point of an inside point of a convex profile is never a vertex; a point that is
    not finite (an integrator's diverging trial step) gives NaNs and rho = inf."""
    best = _INF
    out = (math.nan, math.nan, math.nan, math.nan, math.nan, _INF)
    for i in range(lines.shape[0]):
        ax, ay, ex, ey, inv, nx, ny = (lines[i, 0], lines[i, 1], lines[i, 2], lines[i, 3],
                                       lines[i, 4], lines[i, 5], lines[i, 6])
        s = ((px - ax) * ex + (py - ay) * ey) * inv
        if s <= 0.0 or s >= 1.0:
            if s <= 0.0:
                cx, cy = ax, ay
            else:
                cx, cy = ax + ex, ay + ey
            d2 = (px - cx) ** 2 + (py - cy) ** 2
            if d2 < best:
                d = math.sqrt(d2)
                if d > 0.0:
                    best, out = d2, (d, cx, cy, (px - cx) / d, (py - cy) / d, 0.0)
                else:
                    best, out = d2, (0.0, cx, cy, nx, ny, 0.0)
        else:
            cx, cy = ax + s * ex, ay + s * ey
            d = (px - cx) * nx + (py - cy) * ny
            if d * d < best:
                best, out = d * d, (d, cx, cy, nx, ny, _INF)
    for i in range(arcs.shape[0]):
        ccx, ccy, R, a0, a1 = arcs[i, 0], arcs[i, 1], arcs[i, 2], arcs[i, 3], arcs[i, 4]
        a = math.atan2(py - ccy, px - ccx)
        a = a0 + (a - a0) % (2.0 * math.pi)
        if a <= a1:
            ux, uy = math.cos(a), math.sin(a)
            cx, cy = ccx + R * ux, ccy + R * uy
            d = math.hypot(px - ccx, py - ccy) - R
            if d * d < best:
                best, out = d * d, (d, cx, cy, ux, uy, R)
        else:
            for aa in (a0, a1):
                cx, cy = ccx + R * math.cos(aa), ccy + R * math.sin(aa)
                d2 = (px - cx) ** 2 + (py - cy) ** 2
                if d2 < best:
                    d = math.sqrt(d2)
                    if d > 0.0:
                        best, out = d2, (d, cx, cy, (px - cx) / d, (py - cy) / d, 0.0)
                    else:
                        best, out = d2, (0.0, cx, cy, math.cos(aa), math.sin(aa), 0.0)
    return out

def rectangle(width: float, height: float) -> Profile:
    w, h = width / 2, height / 2
    c = [(-w, -h), (w, -h), (w, h), (-w, h)]
    return polygon(c)


def trapezoid(bottom: float, height: float, left_deg: float, right_deg: float) -> Profile:
    """Trapezoid with its small base `bottom` at the bottom (toward the finger bases) and its
    left/right sides leaning outward by left_deg/right_deg from the vertical."""
    xl = -height * np.tan(np.radians(left_deg))
    xr = bottom + height * np.tan(np.radians(right_deg))
    return polygon([(0.0, 0.0), (bottom, 0.0), (xr, height), (xl, height)])


def half_disk(radius: float) -> Profile:
    """D shape: flat side (2·radius tall) facing -x (finger 1), arc facing +x (finger 2)."""
    return Profile([Arc((0.0, 0.0), radius, -np.pi / 2, np.pi / 2),
                    Line((0.0, radius), (0.0, -radius))])


def disk(radius: float) -> Profile:
    return Profile([Arc((0.0, 0.0), radius, -np.pi, np.pi)])


def polygon(vertices) -> Profile:
    """Convex polygon from counter-clockwise vertices."""
    V = np.asarray(vertices, dtype=float)
    if V.ndim != 2 or V.shape[1] != 2 or len(V) < 3:
        raise ValueError("a polygon needs at least 3 (x, y) vertices")
    n = len(V)
    for i in range(n):
        a, b, c = V[i], V[(i + 1) % n], V[(i + 2) % n]
        e1, e2 = b - a, c - b
        if e1[0] * e2[1] - e1[1] * e2[0] <= 0:
            raise ValueError(
                f"vertex {(i + 1) % n} makes the polygon non-convex or clockwise; "
                "give convex vertices counter-clockwise"
            )
    return Profile([Line(tuple(V[i]), tuple(V[(i + 1) % n])) for i in range(n)])


def profile_for(spec) -> Profile:
    """The profile of a scenario's `object` section (drake_pinch.scenario.ObjectSpec)."""
    if spec.shape == "parallel":
        return rectangle(spec.width, spec.height or 0.04)
    if spec.shape == "trapezoid":
        a, b = spec.side_angles_deg
        return trapezoid(spec.width, spec.height or 0.05, a, b)
    if spec.shape == "halfdisk":
        return half_disk(spec.radius)
    if spec.shape == "disk":
        return disk(spec.radius)
    if spec.shape == "polygon":
        return polygon(spec.vertices)
    # 3-D objects (the 3-D hand of Section 7): the section through the COM in the grasp plane.
    if spec.shape == "cube":
        return rectangle(spec.side, spec.side)
    if spec.shape == "sphere":
        return disk(spec.radius)
    if spec.shape == "mesh":
        return polygon(mesh_section(spec.mesh))
    raise ValueError(f"object.shape '{spec.shape}' is unknown")


def mesh_section(path: str) -> np.ndarray:
    """Counter-clockwise convex hull (N, 2) of a .obj's vertices projected on its x-y plane:
    the object's outline in the grasp plane when the mesh frame is aligned with {P}."""
    from pathlib import Path

    from scipy.spatial import ConvexHull

    if not Path(path).is_file():
        raise ValueError(f"object.mesh file '{path}' does not exist")
    V = [[float(v) for v in line.split()[1:3]] for line in Path(path).read_text().splitlines()
         if line.startswith("v ")]
    P = np.unique(np.asarray(V, dtype=float).reshape(-1, 2), axis=0)
    if len(P) < 3:
        raise ValueError(f"'{path}' has fewer than 3 distinct vertices in x-y")
    return P[ConvexHull(P).vertices]  # 2-D hulls come counter-clockwise


def moment_of_inertia(profile: Profile, mass: float) -> float:
    """Central I_z of a uniform lamina of this profile, kg m²."""
    return mass * profile.polar_moment / profile.area
