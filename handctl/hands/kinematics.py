"""Forward kinematics of the right Allegro hand, vectorised over a batch of joint vectors.

The chain data come from ``data/allegro_right.json`` (the public URDF; see its ``source``).
Palm frame: origin on the knuckle line, fingers along +z, palmar side +x, +y toward the
index finger. Joint vector order is the hardware's: index 0-3, middle 4-7, ring 8-11,
thumb 12-15, radians.

Per finger there are five frames, in the palm frame: ``0`` after joint 0 (abduction or
thumb rotation), ``1``-``3`` after joints 1-3 (the proximal, medial and distal links start
there) and ``4`` the fingertip centre (a 12 mm sphere). A link's palmar face is at
``x = +9.8 mm`` in its own frame.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import CommandRangeError, ConfigError
from .frames import rot_rpy

__all__ = ["AllegroKinematics", "HandFrames", "FINGERS", "load_allegro_data", "default_kinematics", "LINK_SUFFIXES"]

FINGERS = ("index", "middle", "ring", "thumb")
N_FRAMES = 5  # frames per finger: after joints 0..3, then the fingertip centre
#: link name suffix of frames 0..4 of a finger: ``index_0`` .. ``index_3``, ``index_tip``
LINK_SUFFIXES = ("0", "1", "2", "3", "tip")
_CHUNK = 64  # joint vectors per pass of a long batch


@lru_cache(maxsize=1)
def load_allegro_data() -> dict[str, Any]:
    """The packaged Allegro description (parsed once)."""
    text = resources.files("handctl.hands").joinpath("data/allegro_right.json").read_text(encoding="utf-8")
    return dict(json.loads(text))


@dataclass(frozen=True, eq=False)
class HandFrames:
    """Frames of every finger for a batch of ``B`` joint vectors, in the palm frame.

    :ivar rot: (B, 4, 5, 3, 3) rotation of each frame (columns: the frame's axes).
    :ivar pos: (B, 4, 5, 3) origin of each frame, m.
    """

    rot: NDArray[np.float64]
    pos: NDArray[np.float64]


class AllegroKinematics:
    """The 16-joint chain, limits and batch forward kinematics.

    :param data: the parsed description; the packaged file by default.
    """

    def __init__(self, data: dict[str, Any] | None = None) -> None:
        d = load_allegro_data() if data is None else data
        fingers = [d["fingers"][f] for f in FINGERS]
        self.joint_names: tuple[str, ...] = tuple(j["name"] for f in fingers for j in f["joints"])
        self.lower = np.array([j["lower"] for f in fingers for j in f["joints"]], dtype=np.float64)
        self.upper = np.array([j["upper"] for f in fingers for j in f["joints"]], dtype=np.float64)
        self.base_rot = np.stack([rot_rpy(*f["base_rpy"]) for f in fingers])  # (4, 3, 3)
        self.base_pos = np.array([f["base_xyz"] for f in fingers], dtype=np.float64)  # (4, 3)
        # joint 0's origin is the base transform (the JSON lists it as zero)
        self.origins = np.array([[j["origin_xyz"] for j in f["joints"]] for f in fingers], dtype=np.float64)  # (4,4,3)
        axes = np.array([[j["axis"] for j in f["joints"]] for f in fingers], dtype=np.float64)
        self.axes = axes / np.linalg.norm(axes, axis=-1, keepdims=True)  # (4, 4, 3)
        self.tip_offset = np.array([f["tip_offset_xyz"] for f in fingers], dtype=np.float64)  # (4, 3)
        self.tip_radius_m = float(d["fingertip"]["radius"])
        self.link_half_thickness_m = 0.5 * float(d["link_cross_section_xy"][0])
        self.palm_size_m = np.array(d["palm"]["size_xyz"], dtype=np.float64)
        self.palm_center_m = np.array(d["palm"]["center_xyz"], dtype=np.float64)
        # Link lengths along z of each link frame 1..3 (to the next joint, or to the tip centre).
        self.link_lengths = np.concatenate([self.origins[:, 2:, 2], self.tip_offset[:, 2:3]], axis=1)  # (4, 3)
        # Skew matrices and outer products of the axes, for Rodrigues' formula in batch.
        a = self.axes
        z = np.zeros(a.shape[:-1])
        self._k = np.stack([np.stack([z, -a[..., 2], a[..., 1]], -1),
                            np.stack([a[..., 2], z, -a[..., 0]], -1),
                            np.stack([-a[..., 1], a[..., 0], z], -1)], -2)  # (4, 4, 3, 3)
        self._kk = self._k @ self._k
        self._eye = np.eye(3)
        # the offset of each frame from the previous one in that frame's parent link:
        # origins of joints 1..3, then the fingertip centre, as column vectors (4, 4, 3, 1)
        self._memo: tuple[bytes, NDArray[np.float64], NDArray[np.float64]] | None = None  # see forward()
        self._offsets = np.ascontiguousarray(
            np.concatenate([self.origins[:, 1:], self.tip_offset[:, None]], axis=1)[..., None])

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def link_names(self) -> tuple[str, ...]:
        """Every link a sensor can sit on: ``palm`` and ``<finger>_<0..3|tip>``."""
        return ("palm",) + tuple(f"{f}_{k}" for f in FINGERS for k in LINK_SUFFIXES)

    def link_frame(self, link: str) -> tuple[int, int]:
        """``(finger, frame)`` of a link name, frame 0..4 as in :meth:`forward`; the palm is
        ``(-1, -1)``.

        :raises ConfigError: for a name that is not in :attr:`link_names`.
        """
        if link == "palm":
            return (-1, -1)
        finger, _, suffix = link.rpartition("_")
        if finger in FINGERS and suffix in LINK_SUFFIXES:
            return (FINGERS.index(finger), LINK_SUFFIXES.index(suffix))
        raise ConfigError(f"unknown hand link {link!r}: use one of {', '.join(self.link_names)}")

    def limits(self) -> dict[str, tuple[float, float]]:
        """Joint name -> ``(lower, upper)`` rad, for ``DeviceInfo.limits``."""
        return {n: (float(lo), float(hi)) for n, lo, hi in zip(self.joint_names, self.lower, self.upper)}

    def clamp(self, q: ArrayLike) -> NDArray[np.float64]:
        """``q`` clipped into the joint limits (for poses defined outside them, such as the
        URDF zero pose whose thumb rotation lies below its lower limit; never for commands)."""
        return np.clip(np.asarray(q, dtype=np.float64), self.lower, self.upper)

    def zero_pose(self) -> NDArray[np.float64]:
        """The URDF zero pose made feasible: thumb rotation raised to its lower limit."""
        return self.clamp(np.zeros(self.n_joints))

    def check(self, q: ArrayLike) -> NDArray[np.float64]:
        """``q`` as a (16,) array when every joint is within its limits.

        :raises CommandRangeError: naming the first joint outside its range.
        """
        v = np.asarray(q, dtype=np.float64)
        if v.shape != (self.n_joints,):
            raise CommandRangeError(f"expected {self.n_joints} joint angles, got shape {v.shape}")
        bad = np.flatnonzero(~((v >= self.lower - 1e-12) & (v <= self.upper + 1e-12)))
        if bad.size:
            i = int(bad[0])
            raise CommandRangeError(f"joint {self.joint_names[i]} = {v[i]:.4f} rad is outside "
                                    f"[{self.lower[i]:.4f}, {self.upper[i]:.4f}] rad")
        return v

    def forward(self, q: ArrayLike) -> HandFrames:
        """Frames of every finger for joint vectors ``q`` ((16,) or (B, 16), rad).

        Joint values are used as given (limits are the caller's business, see
        :meth:`check`), so the reference can be evaluated anywhere.
        """
        qa = np.asarray(q, dtype=np.float64)
        key = qa.tobytes() if qa.shape == (16,) else None
        if key is not None:
            # one joint vector equal byte for byte to the last single one gets copies of its
            # frames: in a closed loop the simulated sensors and the controller's map ask
            # for the same joints in turn (a deterministic function of the bytes, so the
            # same values; copies, so a caller may still write into what it gets)
            memo = self._memo
            if memo is not None and memo[0] == key:
                return HandFrames(rot=memo[1].copy(), pos=memo[2].copy())
        qb = qa.reshape(-1, 4, 4)  # (B, finger, joint)
        bsz = qb.shape[0]
        rot = np.empty((bsz, 4, N_FRAMES, 3, 3))
        pos = np.empty((bsz, 4, N_FRAMES, 3))
        # a long batch in chunks, so that the temporaries stay small (and in cache); every
        # value depends on its own joint vector only, so the chunking changes nothing
        for b in range(0, bsz, _CHUNK):
            self._chain(qb[b:b + _CHUNK], rot[b:b + _CHUNK], pos[b:b + _CHUNK])
        if key is not None:
            self._memo = (key, rot.copy(), pos.copy())
        return HandFrames(rot=rot, pos=pos)

    def _chain(self, qb: NDArray[np.float64], rot: NDArray[np.float64], pos: NDArray[np.float64]) -> None:
        """Fill ``rot`` (B, 4, 5, 3, 3) and ``pos`` (B, 4, 5, 3) from joints ``qb`` (B, 4, 4)."""
        c = np.cos(qb)[..., None, None]
        s = np.sin(qb)[..., None, None]
        # Rodrigues: R = I + sin q K + (1 - cos q) K^2, for all joints at once (evaluated in
        # that order, in place: the same roundings as the textbook expression)
        rj = s * self._k
        rj += self._eye
        rj += (1.0 - c) * self._kk  # (B, 4, 4, 3, 3)
        # the chain of rotations, each product written straight into its frame (one batched
        # 3x3 product per joint; the same matmul calls as one joint at a time, so the same bits)
        np.matmul(self.base_rot, rj[:, :, 0], out=rot[:, :, 0])
        for j in range(1, 4):
            np.matmul(rot[:, :, j - 1], rj[:, :, j], out=rot[:, :, j])
        rot[:, :, 4] = rot[:, :, 3]
        # link offsets rotated into the palm frame, all four in one matrix-vector product,
        # then summed along each finger in chain order (accumulate adds left to right)
        step = np.empty((qb.shape[0], 4, N_FRAMES, 3, 1))
        step[:, :, 0, :, 0] = self.base_pos
        np.matmul(rot[:, :, :4], self._offsets, out=step[:, :, 1:])
        np.add.accumulate(step[..., 0], axis=2, out=pos)

    def finger_frames(self, q: ArrayLike, finger: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """One finger's frames: ``forward(q).rot[:, finger]`` (B, 5, 3, 3) and
        ``forward(q).pos[:, finger]`` (B, 5, 3), without the other three fingers' chains.

        The same values bit for bit: the sines and cosines are taken over every joint in
        the same chunks as :meth:`forward` (a vectorised function may round by array
        length), then the finger's products are the same 3x3 matrix calls on the same data.

        :param finger: 0 index .. 3 thumb.
        """
        f = int(finger)
        if not 0 <= f < 4:
            raise ConfigError(f"finger must be 0..3 (index, middle, ring, thumb), got {finger}")
        qb = np.asarray(q, dtype=np.float64).reshape(-1, 4, 4)
        bsz = qb.shape[0]
        rot = np.empty((bsz, N_FRAMES, 3, 3))
        pos = np.empty((bsz, N_FRAMES, 3))
        for b in range(0, bsz, _CHUNK):
            self._finger_chain(qb[b:b + _CHUNK], f, rot[b:b + _CHUNK], pos[b:b + _CHUNK])
        return rot, pos

    def _finger_chain(self, qb: NDArray[np.float64], f: int, rot: NDArray[np.float64],
                      pos: NDArray[np.float64]) -> None:
        """:meth:`_chain` for finger ``f`` only: ``rot`` (B, 5, 3, 3), ``pos`` (B, 5, 3)."""
        c = np.cos(qb)[:, f, :, None, None]  # every joint, as _chain; then the finger's four
        s = np.sin(qb)[:, f, :, None, None]
        rj = s * self._k[f]
        rj += self._eye
        rj += (1.0 - c) * self._kk[f]  # (B, 4, 3, 3)
        np.matmul(self.base_rot[f], rj[:, 0], out=rot[:, 0])
        for j in range(1, 4):
            np.matmul(rot[:, j - 1], rj[:, j], out=rot[:, j])
        rot[:, 4] = rot[:, 3]
        step = np.empty((qb.shape[0], N_FRAMES, 3, 1))
        step[:, 0, :, 0] = self.base_pos[f]
        np.matmul(rot[:, :4], self._offsets[f], out=step[:, 1:])
        np.add.accumulate(step[..., 0], axis=1, out=pos)

    def fingertips(self, q: ArrayLike) -> NDArray[np.float64]:
        """(B, 4, 3) fingertip sphere centres in the palm frame, m."""
        return self.forward(q).pos[:, :, 4]


@lru_cache(maxsize=1)
def default_kinematics() -> AllegroKinematics:
    """A shared instance built from the packaged data."""
    return AllegroKinematics()
