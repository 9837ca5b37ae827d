"""The support rule: which part of the cloud is the object the hand reaches for.

The map's floor rule (``mapping.py``, rule 3) removes a flat support surface, but an object
often stands on something narrower than a table: a ball on a post, a pencil in a pen
holder, a business card in a card holder, a file in a file holder. Those supports pass the
graspable-space and floor rules and pull the cloud's centre and principal axes away from
the part to be grasped (seed 11 diagnostics, ``handctl/cli/experiments/p2gi_diagnose.py``:
on the 20 mm ball on its post, 21 of 48 cloud points lay on the post; on the pencil, 29 of
47 on the holder).

What a real rig can use is the cloud, the hand pose (which way is up) and the fact that
a support holds an object **from below**. The rule therefore looks at the cloud along the
world vertical only:

1. the points' heights (the world up direction expressed in the hand frame, dotted with
   each point) are sorted, and the cloud is split wherever two consecutive heights are
   more than ``gap_m`` apart: a horizontal slab of empty space;
2. the highest piece holding at least ``min_points`` points is the object; every piece
   below it is a support, and pieces above it with fewer points are strays (a reading of
   something behind the object, cone noise).

A bare object the sensors cover without a vertical hole stays whole, which is the case
for the cylinders, the plate and the spheres without a post whenever the reach scans them
top to bottom. Why the cut is a *gap* and not a change of width: the VL6180X cone (25
degrees) blurs the cloud by up to ~20 mm at 100 mm, so the horizontal spread of a height
layer measured from a one-sided scan did not tell a post from the lower half of the same
ball in the diagnostics (spread ratios of object and support layers overlapped), while a
support is almost always scanned from further away than the part the hand closes on, and
its cloud is separated from the part's by the unscanned junction. The price: a tall object
scanned at its top and its bottom with nothing in between (a 120 mm cylinder on a low
power approach) loses its bottom piece; it does so identically when the decoders are
trained and when they are used, so they learn the features of the cloud as cut.

Cost: one sort of the cloud's heights, ``O(K log K)`` for K points.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict, Field

from ..errors import ConfigError

__all__ = ["SupportRule", "object_mask", "object_rows"]

F = NDArray[np.float64]


class SupportRule(BaseModel):
    """Parameters of :func:`object_mask` (lengths in m).

    :ivar gap_m: the empty vertical slab that separates an object from what holds it, m
        (12 mm: three times the map's 4 mm point spacing, so a surface scanned at the
        map's density is never cut, and below the 14-36 mm holes the diagnostics saw
        between a part and its support).
    :ivar min_points: fewest points a piece must hold to be the object (fewer: strays).
    :ivar enabled: ``False`` keeps the whole cloud (the rule's ablation).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    gap_m: float = Field(default=0.012, gt=0.0, le=0.2)
    min_points: int = Field(default=4, ge=1)
    enabled: bool = True


def object_mask(points_hand_m: ArrayLike, up_hand: ArrayLike, rule: SupportRule | None = None) -> NDArray[np.bool_]:
    """Which points are the object (True) rather than its support or strays.

    :param points_hand_m: (K, 3) cloud in the hand frame, m (any frame works, as long as
        ``up_hand`` is the world's vertical in the same frame).
    :param up_hand: (3,) unit vector of the world's up direction in that frame (the third
        row of the hand-to-world rotation).
    :param rule: the parameters (defaults of :class:`SupportRule` when None).
    :returns: (K,) boolean mask; all True for an empty cloud, a disabled rule or a cloud
        with no vertical gap.
    :raises ConfigError: when the shapes are wrong or ``up_hand`` is not a unit vector (within 1e-3).
    """
    p = np.asarray(points_hand_m, dtype=np.float64)
    mask = object_rows(p, up_hand, rule)
    return np.ones(len(p), dtype=bool) if mask is None else mask


def object_rows(points_hand_m: ArrayLike, up_hand: ArrayLike,
                rule: SupportRule | None = None) -> NDArray[np.bool_] | None:
    """:func:`object_mask`, with ``None`` for "every point" (no copy of the cloud needed:
    the controller's common case).

    :raises ConfigError: as :func:`object_mask`.
    """
    r = rule if rule is not None else _DEFAULT
    p = np.asarray(points_hand_m, dtype=np.float64)
    up = np.asarray(up_hand, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or up.shape != (3,):
        raise ConfigError(f"object_mask: points must be (K, 3) and up (3,), got {p.shape} and {up.shape}")
    norm = math.sqrt(float(up @ up))  # the same correctly rounded square root as np.sqrt
    if not (math.isfinite(norm) and abs(norm - 1.0) < 1e-3):
        raise ConfigError(f"object_mask: up_hand must be a unit vector (the world's up in the points' frame), "
                          f"its length is {norm:.6g}")
    up = up / norm
    k = len(p)
    if not r.enabled or k < 2:
        return None
    h = p @ up
    # No gap can exceed the whole height range: the sorted differences are each at most
    # ``max - min`` exactly, and rounding is monotonic, so when the rounded range is not
    # above ``gap_m`` no rounded difference is either (a nan height fails this test and
    # takes the sort below). The common case, a cloud with no vertical hole, skips the sort.
    if float(h.max()) - float(h.min()) <= r.gap_m:
        return None
    order = np.argsort(h, kind="stable")
    hs = h[order]
    breaks = ((hs[1:] - hs[:-1]) > r.gap_m).nonzero()[0]  # np.diff is this subtraction
    if breaks.size == 0:
        return None
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks + 1, [k]])
    big = np.flatnonzero(ends - starts >= r.min_points)
    piece = int(big[-1]) if big.size else len(starts) - 1
    mask = np.zeros(k, dtype=bool)
    mask[order[starts[piece]:ends[piece]]] = True
    return mask


_DEFAULT = SupportRule()
