"""The hand as an occluder of its own sensors.

A sensor embedded in the palmar skin also sees the hand's other links: the thumb crossing
in front of the index when the hand closes, the fingertips of a curled finger. The hand is
modelled here by its URDF collision boxes (one per link, four links per digit), the palm
box and the four 12 mm fingertip spheres. Every box and sphere is cast against every ray
in one vectorised pass; a sensor never sees the link it sits on (nor, for the fingertip
sensors, its own fingertip sphere and distal link, which overlap).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ...hands import SensorMount
from ...hands.kinematics import FINGERS, AllegroKinematics, HandFrames, load_allegro_data

__all__ = ["HandOccluders"]

F = NDArray[np.float64]
_LINK_KEYS = ("base", "proximal", "medial", "distal")  # the JSON's names for links 0..3


class HandOccluders:
    """Boxes and spheres of the hand, with which sensor may see which.

    :param kin: the kinematics whose frames place the boxes.
    :param mounts: the sensors, to mask each one's own link.
    :param cone: rays per sensor.
    """

    def __init__(self, kin: AllegroKinematics, mounts: tuple[SensorMount, ...], cone: int) -> None:
        boxes = load_allegro_data()["collision_boxes_link_frame"]
        finger, frame, centre, half = [], [], [], []
        for f, name in enumerate(FINGERS):
            table = boxes["thumb" if name == "thumb" else "finger"]
            for link, key in enumerate(_LINK_KEYS):
                finger.append(f)
                frame.append(link)
                centre.append(table[key]["center"])
                half.append(np.asarray(table[key]["size"]) / 2)
        self.box_finger = np.array(finger)
        self.box_frame = np.array(frame)
        self.box_centre = np.array(centre, dtype=np.float64)  # (K, 3) in link frames
        self.box_half = np.array(half, dtype=np.float64)  # (K, 3)
        self.palm_centre = kin.palm_center_m.copy()
        self.palm_half = kin.palm_size_m / 2
        self.tip_radius = kin.tip_radius_m
        # visible[k, s]: may sensor s see box k? (the last row of boxes is the palm)
        n_box = len(finger)
        vis_box = np.ones((n_box + 1, len(mounts)), dtype=bool)
        vis_tip = np.ones((4, len(mounts)), dtype=bool)
        for s, m in enumerate(mounts):
            m_finger, m_frame = kin.link_frame(m.link)
            own = 3 if m_frame == 4 else m_frame
            vis_box[:n_box][(self.box_finger == m_finger) & (self.box_frame == own), s] = False
            if m_frame >= 3:
                vis_tip[m_finger, s] = False
        self._vis_box = np.repeat(vis_box, cone, axis=1)  # per ray
        self._vis_tip = np.repeat(vis_tip, cone, axis=1)

    def cast(self, frames: HandFrames, r_wh: F, p_wh: F, ox: F, oy: F, oz: F, dx: F, dy: F, dz: F) -> F:
        """Nearest hit on the hand per ray, m (``inf``: none). Rays are (B, N) with N =
        sensors x cone rays in sensor order; hand poses ``r_wh`` (B, 3, 3), ``p_wh`` (B, 3)."""
        rot = frames.rot[:, self.box_finger, self.box_frame]  # (B, K, 3, 3) in the palm frame
        pos = frames.pos[:, self.box_finger, self.box_frame] + (rot @ self.box_centre[:, :, None])[..., 0]
        # append the palm (identity in the palm frame)
        bsz = rot.shape[0]
        rot = np.concatenate([rot, np.broadcast_to(np.eye(3), (bsz, 1, 3, 3))], axis=1)
        pos = np.concatenate([pos, np.broadcast_to(self.palm_centre, (bsz, 1, 3))], axis=1)
        half = np.vstack([self.box_half, self.palm_half])  # (K+1, 3)
        rw = r_wh[:, None] @ rot  # (B, K, 3, 3) box axes in the world
        cw = (r_wh[:, None] @ pos[..., None])[..., 0] + p_wh[:, None, :]  # (B, K, 3)
        o = np.stack([ox, oy, oz], axis=1)[:, None]  # (B, 1, 3, N)
        d = np.stack([dx, dy, dz], axis=1)[:, None]
        rt = np.swapaxes(rw, -1, -2)
        lo = rt @ (o - cw[..., None])  # (B, K, 3, N) origins in box frames
        ld = rt @ d
        # slab method; a component below 1e-12 is nudged to 1e-12, which gives the right
        # answer for parallel rays (an unbounded interval inside the slab, none outside)
        inv = 1.0 / np.where(np.abs(ld) < 1e-12, 1e-12, ld)
        h = half[None, :, :, None]
        t1 = (-h - lo) * inv
        t2 = (h - lo) * inv
        enter = np.minimum(t1, t2).max(axis=2)
        leave = np.maximum(t1, t2).min(axis=2)
        t_box = np.where((enter <= leave) & (leave >= 0.0), np.maximum(enter, 0.0), np.inf)
        t_box = np.where(self._vis_box, t_box, np.inf).min(axis=1)  # (B, N)
        # fingertip spheres
        tips = (r_wh[:, None] @ frames.pos[:, :, 4, :, None])[..., 0] + p_wh[:, None, :]  # (B, 4, 3)
        p = o[:, 0][:, None] - tips[..., None]  # (B, 4, 3, N)
        b = (p * d[:, 0][:, None]).sum(axis=2)
        k = (p * p).sum(axis=2) - self.tip_radius**2
        disc = b * b - k
        root = np.sqrt(np.maximum(disc, 0.0))
        t_tip = np.where((disc >= 0) & (-b + root >= 0), np.maximum(-b - root, 0.0), np.inf)
        t_tip = np.where(self._vis_tip, t_tip, np.inf).min(axis=1)
        return np.asarray(np.minimum(t_box, t_tip))
