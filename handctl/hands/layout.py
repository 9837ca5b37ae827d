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
:mod:`.kinematics` (``<finger>_1`` .. ``_3`` at joints 1..3, ``<finger>_tip`` the fingertip centre).
"""

from __future__ import annotations

import math

from .kinematics import FINGERS, LINK_SUFFIXES, AllegroKinematics, default_kinematics
from .mount import SensorMount

__all__ = ["p2gi_layout"]


def _tilted(deg: float) -> tuple[float, float, float]:
    """Palmar normal +x tilted toward +z (distal) by ``deg`` (negative: proximally)."""
    a = math.radians(deg)
    return (math.cos(a), 0.0, math.sin(a))


def p2gi_layout(kin: AllegroKinematics | None = None, *, segment_tilt_deg: float = 20.0,
                tip_tilt_deg: float = 45.0) -> tuple[SensorMount, ...]:
    """The 16 mounts of the table above, on the links of ``kin`` (the packaged Allegro)."""
    k = kin if kin is not None else default_kinematics()
    face = 1000.0 * k.link_half_thickness_m  # palmar face at x = +9.8 mm
    side = 0.5 * 27.5  # radial face at y = +13.75 mm
    r_tip = 1000.0 * k.tip_radius_m
    mounts: list[SensorMount] = []
    for f, finger in enumerate(FINGERS):
        lengths = 1000.0 * k.link_lengths[f]  # links 1, 2, 3 (distal: to the tip centre), mm
        segments = [(2, "proximal", -segment_tilt_deg)] if finger == "thumb" else \
            [(1, "proximal", -segment_tilt_deg), (2, "medial", segment_tilt_deg)]
        for link, label, tilt in segments:
            mounts.append(SensorMount.pointing(f"{finger}_{label}", f"{finger}_{LINK_SUFFIXES[link]}",
                                               (face, 0.0, 0.5 * float(lengths[link - 1])), _tilted(tilt)))
        mounts.append(SensorMount.pointing(f"{finger}_tip", f"{finger}_3", (face, 0.0, 0.5 * float(lengths[2])),
                                           (1.0, 0.0, 0.0)))
        d45 = _tilted(tip_tilt_deg)
        mounts.append(SensorMount.pointing(f"{finger}_tip45", f"{finger}_tip", (r_tip * d45[0], 0.0, r_tip * d45[2]),
                                           d45))
        if finger == "index":
            mounts.append(SensorMount.pointing("index_lateral", f"{finger}_3", (0.0, side, 0.5 * float(lengths[2])),
                                               (0.0, 1.0, 0.0)))
    return tuple(mounts)
