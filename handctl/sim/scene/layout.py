"""The 16-sensor layout of seed 000 (section II-A) mapped onto the Allegro hand's links.

The paper's rules: one sensor on each finger segment, tilted 20 degrees from the surface
normal so that sensors on one finger do not see the same spot; two on each fingertip (one
toward the palmar side, one tilted 45 degrees); one more on the lateral side of the index
fingertip. On a 4-digit hand (index, middle, ring, thumb) that is 16 sensors when the
"segments" are the proximal and medial phalanges of the three fingers and the proximal
phalanx of the thumb (its distal phalanx is its fingertip):

=====  ===================  =====  ==================================================
index  name                 link   mounting (link frame; +x palmar, +z toward the tip)
=====  ===================  =====  ==================================================
0      index_proximal       1      mid-link palmar face, tilted 20 deg proximally
1      index_medial         2      mid-link palmar face, tilted 20 deg distally
2      index_tip            3      distal link palmar face, along the palmar normal
3      index_tip45          tip    fingertip sphere, 45 deg between palmar and distal
4      index_lateral        3      radial side (+y) of the distal link, along +y
5-8    middle_...           as the index, without the lateral sensor
9-12   ring_...             as the middle finger
13     thumb_proximal       2      thumb proximal phalanx (the 51 mm link), 20 deg proximally
14     thumb_tip            3      thumb distal link palmar face
15     thumb_tip45          tip    thumb fingertip sphere, 45 deg
=====  ===================  =====  ==================================================

Alternating the tilt (proximal segment back, medial segment forward) makes the two
segment sensors of a finger diverge even when the finger curls. Link frames follow
:mod:`.kinematics` (frame 1..3 at joints 1..3, frame 4 the fingertip centre).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .kinematics import FINGERS, AllegroKinematics

__all__ = ["SensorMount", "p2gi_layout", "cone_directions"]


@dataclass(frozen=True)
class SensorMount:
    """Where a sensor sits: finger index (0 index .. 3 thumb), frame index 0..4 of that
    finger, and its origin and viewing direction in that frame (m, unit vector)."""

    name: str
    finger: int
    frame: int
    position: tuple[float, float, float]
    direction: tuple[float, float, float]


def _tilted(deg: float) -> tuple[float, float, float]:
    """Palmar normal +x tilted toward +z (distal) by ``deg`` (negative: proximally)."""
    a = math.radians(deg)
    return (math.cos(a), 0.0, math.sin(a))


def p2gi_layout(kin: AllegroKinematics | None = None, *, segment_tilt_deg: float = 20.0,
                tip_tilt_deg: float = 45.0) -> tuple[SensorMount, ...]:
    """The 16 mounts of the table above, on the links of ``kin`` (the packaged Allegro)."""
    k = kin if kin is not None else AllegroKinematics()
    face = k.link_half_thickness_m  # palmar face at x = +9.8 mm
    side = 0.5 * 0.0275  # radial face at y = +13.75 mm
    r_tip = k.tip_radius_m
    mounts: list[SensorMount] = []
    for f, finger in enumerate(FINGERS):
        lengths = k.link_lengths[f]  # links 1, 2, 3 (distal: to the tip centre)
        segments = [(2, "proximal", -segment_tilt_deg)] if finger == "thumb" else \
            [(1, "proximal", -segment_tilt_deg), (2, "medial", segment_tilt_deg)]
        for link, label, tilt in segments:
            mounts.append(SensorMount(f"{finger}_{label}", f, link, (face, 0.0, 0.5 * float(lengths[link - 1])),
                                      _tilted(tilt)))
        mounts.append(SensorMount(f"{finger}_tip", f, 3, (face, 0.0, 0.5 * float(lengths[2])), (1.0, 0.0, 0.0)))
        d45 = _tilted(tip_tilt_deg)
        mounts.append(SensorMount(f"{finger}_tip45", f, 4, (r_tip * d45[0], 0.0, r_tip * d45[2]), d45))
        if finger == "index":
            mounts.append(SensorMount("index_lateral", f, 3, (0.0, side, 0.5 * float(lengths[2])), (0.0, 1.0, 0.0)))
    return tuple(mounts)


def cone_directions(direction: NDArray[np.float64], full_angle_deg: float, ring: int) -> NDArray[np.float64]:
    """(1 + ring, 3) unit rays of a sensor's cone: the central ray, then ``ring`` rays on the
    cone's edge (half the full angle off the centre), evenly spaced around it."""
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    if ring <= 0 or full_angle_deg <= 0:
        return d[None, :]
    helper = np.array([0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(d, helper)
    u /= np.linalg.norm(u)
    v = np.cross(d, u)
    half = math.radians(full_angle_deg) / 2.0
    phi = 2.0 * math.pi * np.arange(ring) / ring
    edge = math.cos(half) * d + math.sin(half) * (np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * v)
    return np.vstack([d[None, :], edge])
