"""Balance metrics: ZMP from contact forces, support polygon, and the ZML distance.

All on flat ground, world frame, metres. Pure numpy: fed by the simulator's contact
extraction (:mod:`top_core.contacts`) or by a force-sensing robot.

Definitions used throughout the stack (the paper's "Analysis of Stability"):
- ZMP: the point on the ground where the horizontal moment of the contact forces vanishes.
  On flat ground it is the centre of pressure, sum(p_i f_z,i) / sum(f_z,i).
- Support polygon: convex hull of the foot contact points (counter-clockwise).
- ZML distance d: signed distance from the ZMP to the support-polygon boundary,
  positive inside. d > 0 means the contact torques can still balance the robot; the
  larger d, the larger the margin before a foot starts to roll.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MIN_NORMAL_FORCE = 1.0  # N: below this total load there is no meaningful ZMP


def convex_hull_2d(points: np.ndarray) -> np.ndarray:
    """(n, 2) -> (m, 2) hull vertices, counter-clockwise (Andrew's monotone chain).

    Collinear points are dropped. Fewer than 3 distinct points return what is there.
    """
    pts = np.unique(np.asarray(points, dtype=np.float64).reshape(-1, 2), axis=0)
    if len(pts) < 3:
        return pts

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[np.ndarray] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-12:
            lower.pop()
        lower.append(p)
    upper: list[np.ndarray] = []
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-12:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def signed_distance_to_polygon(point: np.ndarray, polygon: np.ndarray) -> float:
    """Signed distance (m) from a 2D point to a convex CCW polygon's boundary; positive inside.

    A degenerate polygon (a segment or a point) has no inside: the distance is negative.
    """
    p = np.asarray(point, dtype=np.float64)[:2]
    poly = np.asarray(polygon, dtype=np.float64)[:, :2]
    if len(poly) == 0:
        return float("-inf")
    if len(poly) == 1:
        return -float(np.linalg.norm(p - poly[0]))
    ab = np.roll(poly, -1, axis=0) - poly  # every edge a -> b, closing the polygon
    ap = p - poly
    denom = np.einsum("ij,ij->i", ab, ab)
    safe = np.where(denom > 0.0, denom, 1.0)
    t = np.where(denom > 0.0, np.clip(np.einsum("ij,ij->i", ap, ab) / safe, 0.0, 1.0), 0.0)
    dist = float(np.min(np.linalg.norm(ap - t[:, None] * ab, axis=1)))
    if len(poly) < 3:
        return -dist
    inside = bool(np.all(ab[:, 0] * ap[:, 1] - ab[:, 1] * ap[:, 0] >= 0.0))
    return dist if inside else -dist


@dataclass(frozen=True)
class StabilityMetrics:
    com: np.ndarray  # (3,)
    com_projection: np.ndarray  # (3,), z = ground height
    zmp: np.ndarray  # (3,), NaN when not valid
    zmp_valid: bool
    support_polygon: np.ndarray  # (m, 3) CCW
    zml_distance: float  # m, signed, positive inside; NaN when ZMP not valid
    zmp_inside: bool
    com_margin: float  # m, signed distance of the CoM projection
    left_force: np.ndarray  # (3,) N
    right_force: np.ndarray  # (3,) N
    left_contacts: int
    right_contacts: int


def compute_stability(
    com: np.ndarray,
    contact_points: np.ndarray,
    contact_forces: np.ndarray,
    contact_side: np.ndarray,
) -> StabilityMetrics:
    """Metrics from foot contacts.

    com: (3,) whole-body CoM. contact_points: (n, 3) world positions. contact_forces: (n, 3)
    world-frame forces exerted by the ground on the robot. contact_side: (n,) 0 = left foot,
    1 = right foot.
    """
    com = np.asarray(com, dtype=np.float64)
    pts = np.asarray(contact_points, dtype=np.float64).reshape(-1, 3)
    f = np.asarray(contact_forces, dtype=np.float64).reshape(-1, 3)
    side = np.asarray(contact_side).reshape(-1)
    ground_z = float(np.mean(pts[:, 2])) if len(pts) else 0.0
    com_proj = np.array([com[0], com[1], ground_z])
    hull = convex_hull_2d(pts[:, :2]) if len(pts) else np.zeros((0, 2))
    polygon = np.column_stack([hull, np.full(len(hull), ground_z)]) if len(hull) else np.zeros((0, 3))
    fz = f[:, 2] if len(f) else np.zeros(0)
    total = float(np.sum(fz))
    if total >= MIN_NORMAL_FORCE and np.all(np.isfinite(f)):
        xy = (pts[:, :2] * fz[:, None]).sum(axis=0) / total
        zmp = np.array([xy[0], xy[1], ground_z])
        valid = True
        d = signed_distance_to_polygon(zmp, hull)
    else:
        zmp = np.full(3, np.nan)
        valid = False
        d = float("nan")
    com_margin = signed_distance_to_polygon(com_proj, hull) if len(hull) else float("-inf")
    left = side == 0
    return StabilityMetrics(
        com=com,
        com_projection=com_proj,
        zmp=zmp,
        zmp_valid=valid,
        support_polygon=polygon,
        zml_distance=d,
        zmp_inside=bool(valid and d >= 0.0),
        com_margin=float(com_margin),
        left_force=f[left].sum(axis=0) if left.any() else np.zeros(3),
        right_force=f[~left].sum(axis=0) if (~left).any() else np.zeros(3),
        left_contacts=int(left.sum()),
        right_contacts=int((~left).sum()),
    )
