"""A camera scene with QR-labelled objects, for the vision pre-grasp fakes.

A QR label (version 1, 21 x 21 modules as in the thesis, plus its 4-module quiet zone)
is a flat square of side ``label_m`` seen by a pinhole camera (``hfov_deg`` across the
image width). :func:`render_label` draws one view of it under :class:`ViewConditions`:
distance (the apparent size), yaw and pitch (perspective), defocus blur, sensor noise,
overall light level, a directional light gradient across the image and partial damage
(stains and tears over a share of the code's modules). Everything random comes from the
``rng`` passed in, so a frame is a pure function of its seed.

:class:`QRScene` plugs into ``world.extensions["camera_scene"]``, which ``sim://camera``
renders: its ``view`` callable says, for each frame time, which payload is in view and
how, so a session script can move the simulated hand towards an object.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from ..errors import BackendUnavailableError, ConfigError

__all__ = ["ViewConditions", "QRScene", "RenderBuffers", "render_label", "render_view", "qr_modules", "damage_beyond_capacity",
           "codeword_order_v1"]

QUIET_MODULES = 4


@dataclass(frozen=True)
class ViewConditions:
    """How the label is seen.

    :ivar distance_m: camera to label centre, m.
    :ivar yaw_deg: label rotation about the vertical axis, degrees (0 faces the camera).
    :ivar pitch_deg: label rotation about the horizontal axis, degrees.
    :ivar roll_deg: label rotation in its own plane, degrees.
    :ivar offset: label centre in the image, as a fraction of width/height from the centre.
    :ivar blur_px: Gaussian defocus / motion blur sigma, px.
    :ivar noise: sensor noise sigma, grey levels (0..255).
    :ivar light: overall light level (1 = well lit; 0.15 is a dim room).
    :ivar light_gradient: directional light: brightness changes by this fraction from the
        image centre to its left / right edge (0 = even light).
    :ivar damage: share of the code's modules covered by stains and tears, 0..1.
    :ivar label_m: printed label side including the quiet zone, m.
    """

    distance_m: float = 0.3
    yaw_deg: float = 0.0
    pitch_deg: float = 0.0
    roll_deg: float = 0.0
    offset: tuple[float, float] = (0.0, 0.0)
    blur_px: float = 0.0
    noise: float = 2.0
    light: float = 1.0
    light_gradient: float = 0.0
    damage: float = 0.0
    label_m: float = 0.05


@lru_cache(maxsize=64)
def qr_modules(payload: str) -> NDArray[np.uint8]:
    """The module matrix (1 = dark) of ``payload`` with its quiet zone, via segno; error
    correction level H (about 30 % of the codewords may be lost).

    :raises BackendUnavailableError: (an ImportError) when segno (``handctl[vision]``) is not installed.
    """
    try:
        import segno
    except ImportError as exc:  # typed, so the CLI prints one line naming the extra, not a traceback
        raise BackendUnavailableError(f"drawing QR labels needs segno ({exc}): pip install 'handctl[vision]'",
                                      extra="vision", name="segno") from exc

    qr = segno.make_qr(payload, error="h", boost_error=False)
    core = np.array([list(row) for row in qr.matrix], dtype=np.uint8)
    out = np.pad(core, QUIET_MODULES, constant_values=0)
    out.flags.writeable = False
    return out


def _damage(modules: NDArray[np.uint8], fraction: float, rng: np.random.Generator) -> NDArray[np.uint8]:
    """Cover ``fraction`` of the data modules with small stains (dark) and tears (white).

    The three finder patterns (7 x 7 plus separator) are spared: a damaged finder stops
    detection outright, a different failure from the data loss error correction handles.
    """
    if fraction <= 0:
        return modules
    out = modules.copy()
    q, n = QUIET_MODULES, modules.shape[0] - 2 * QUIET_MODULES
    finder = np.zeros((n, n), dtype=bool)
    finder[:8, :8] = finder[:8, -8:] = finder[-8:, :8] = True
    target = fraction * (~finder).sum()
    covered = np.zeros((n, n), dtype=bool)
    while (covered & ~finder).sum() < target:
        h, w = (int(v) for v in rng.integers(1, 4, size=2))
        r, c = (int(v) for v in rng.integers(0, n, size=2))
        patch = np.zeros((n, n), dtype=bool)
        patch[r:r + h, c:c + w] = True
        patch &= ~finder
        covered |= patch
        out[q:q + n, q:q + n][patch] = int(rng.integers(0, 2))
    return out


def _homography(src: NDArray[np.float64], dst: NDArray[np.float64]) -> NDArray[np.float64]:
    a, b = [], []
    for (x, y), (u, v) in zip(src, dst, strict=True):
        a.append([x, y, 1, 0, 0, 0, -u * x, -u * y])
        a.append([0, 0, 0, x, y, 1, -v * x, -v * y])
        b += [u, v]
    h = np.linalg.solve(np.array(a, dtype=np.float64), np.array(b, dtype=np.float64))
    return np.append(h, 1.0).reshape(3, 3)


def _rotation(yaw: float, pitch: float, roll: float) -> NDArray[np.float64]:
    cy, sy, cp, sp, cr, sr = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch), math.cos(roll), math.sin(roll)
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rx = np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    rz = np.array([[cr, -sr, 0], [sr, cr, 0], [0, 0, 1]])
    return ry @ rx @ rz


class RenderBuffers:
    """Scratch arrays :func:`render_view` reuses from one frame to the next.

    A fresh 640 x 480 float array costs more to map and fault in than to fill (~1.5 ms per
    frame here, against ~3.5 ms for drawing the frame's sensor noise), so a scene that
    renders every camera frame keeps its scratch space. Only working arrays live here: every
    frame returned is a new array. Not for use by two renders at once.
    """

    def __init__(self) -> None:
        self._arrays: dict[tuple[str, tuple[int, ...], str], NDArray[Any]] = {}

    def get(self, name: str, shape: tuple[int, ...], dtype: type[np.generic]) -> NDArray[Any]:
        """The uninitialised scratch array ``name`` of ``shape`` and ``dtype``."""
        key = (name, shape, np.dtype(dtype).str)
        arr = self._arrays.get(key)
        if arr is None:
            arr = self._arrays[key] = np.empty(shape, dtype=dtype)
        return arr


def render_label(payload: str | None, cond: ViewConditions, rng: np.random.Generator, width: int = 640,
                 height: int = 480, hfov_deg: float = 60.0, supersample: int = 2) -> NDArray[np.uint8]:
    """One BGR frame (``height`` x ``width`` x 3, uint8) showing ``payload``'s label
    under ``cond`` (``None``: just the table)."""
    return render_view(payload, cond, rng, width, height, hfov_deg, supersample)[0]


def render_view(payload: str | None, cond: ViewConditions, rng: np.random.Generator, width: int = 640,
                height: int = 480, hfov_deg: float = 60.0, supersample: int = 2,
                buffers: RenderBuffers | None = None) -> tuple[NDArray[np.uint8], NDArray[np.uint8] | None]:
    """:func:`render_label`, also returning the printed (damaged) module matrix with its quiet
    zone (``None`` without a payload), so an evaluation can tell which frames no decoder could
    read (:func:`damage_beyond_capacity`). Same random draws as :func:`render_label`.

    :param buffers: scratch space kept between frames (:class:`RenderBuffers`); the frame is
        the same with or without it."""
    scratch = buffers if buffers is not None else RenderBuffers()
    f = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
    modules = None
    # The table: mid-grey reflectance 0.55 with a faint texture drawn coarse (one value per
    # 16 x 16 px cell, cheap and still seeded). Every pixel of a cell has the same reflectance,
    # so the lit table, (0.55 + 0.02 z) * light(column) * 255, is computed once per cell row
    # and column and then copied down the cell's 16 rows: the same operations on the same
    # values as lighting every pixel, without full-frame temporaries.
    coarse = rng.standard_normal((height // 16 + 1, width // 16 + 1))
    cells = 0.55 + 0.02 * coarse
    cell_col = np.arange(width) // 16
    xs_norm = (np.arange(width) - width / 2.0) / (width / 2.0)
    light = cond.light * (1.0 + cond.light_gradient * xs_norm)
    lit_rows = cells[:, cell_col] * light
    lit_rows *= 255.0
    rows = scratch.get("lit", (lit_rows.shape[0] * 16, width), np.float64)
    rows.reshape(lit_rows.shape[0], 16, width)[...] = lit_rows[:, None, :]  # each cell row 16 times
    img = rows[:height]
    if payload is not None:
        modules = _damage(np.asarray(qr_modules(payload)), cond.damage, rng)
        modules.flags.writeable = False
        m = modules.shape[0]
        half = cond.label_m / 2.0
        corners = np.array([[-half, -half, 0], [half, -half, 0], [half, half, 0], [-half, half, 0]])
        rot = _rotation(math.radians(cond.yaw_deg), math.radians(cond.pitch_deg), math.radians(cond.roll_deg))
        centre = np.array([cond.offset[0] * cond.distance_m * width / (2 * f),
                           cond.offset[1] * cond.distance_m * height / (2 * f), cond.distance_m])
        cam = corners @ rot.T + centre
        if np.all(cam[:, 2] > 1e-3):
            img_pts = np.stack([f * cam[:, 0] / cam[:, 2] + width / 2.0, f * cam[:, 1] / cam[:, 2] + height / 2.0], axis=1)
            label_pts = np.array([[0, 0], [m, 0], [m, m], [0, m]], dtype=np.float64)
            inv = np.linalg.inv(_homography(label_pts, img_pts))
            x0, y0 = np.floor(img_pts.min(axis=0)).astype(int)
            x1, y1 = np.ceil(img_pts.max(axis=0)).astype(int)
            x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, width), min(y1, height)
            if x1 > x0 and y1 > y0:
                s = supersample
                ys, xs = np.mgrid[y0:y1:1.0 / s, x0:x1:1.0 / s] + 0.5 / s
                den = inv[2, 0] * xs + inv[2, 1] * ys + inv[2, 2]
                u = (inv[0, 0] * xs + inv[0, 1] * ys + inv[0, 2]) / den
                v = (inv[1, 0] * xs + inv[1, 1] * ys + inv[1, 2]) / den
                inside = (u >= 0) & (u < m) & (v >= 0) & (v < m)
                ui = np.clip(u.astype(int), 0, m - 1)
                vi = np.clip(v.astype(int), 0, m - 1)
                # paper white 0.9, ink 0.08 (reflectance)
                label = np.where(modules[vi, ui] == 1, 0.08, 0.9)
                table = cells[np.arange(y0, y1) // 16][:, cell_col[x0:x1]]  # the box's table reflectance
                hi_res = np.repeat(np.repeat(table, s, axis=0), s, axis=1)  # = np.kron(table, ones((s, s)))
                hi_res = np.where(inside, label, hi_res)
                box = hi_res.reshape(y1 - y0, s, x1 - x0, s).mean(axis=(1, 3))
                box *= light[x0:x1]
                box *= 255.0
                img[y0:y1, x0:x1] = box  # relit: the label's pixels are no longer their cell's
    if cond.blur_px > 0:
        img = ndimage.gaussian_filter(img, cond.blur_px, output=scratch.get("blurred", (height, width), np.float64))
    if cond.noise > 0:
        noise = rng.standard_normal(dtype=np.float32, out=scratch.get("noise", (height, width), np.float32))
        noise *= np.float32(cond.noise)  # float32 x float32, as the expression it replaces computed it
        img += noise
    np.round(img, out=img)
    np.clip(img, 0, 255, out=img)
    grey = img.astype(np.uint8)  # exact: integers in 0..255
    out = np.empty((height, width, 3), dtype=np.uint8)
    for channel in range(3):
        out[:, :, channel] = grey
    return out, modules


def _function_modules_v1() -> NDArray[np.bool_]:
    """Modules of a version-1 symbol (21 x 21) that carry no data (ISO/IEC 18004 section 6.3):
    finder patterns with separators, timing patterns, format information, the dark module."""
    n = 21
    f = np.zeros((n, n), dtype=bool)
    f[:9, :9] = True          # top-left finder + separator + its format information
    f[:9, n - 8:] = True      # top-right finder + separator, format information below it
    f[n - 8:, :9] = True      # bottom-left finder + separator + dark module, format information right of it
    f[6, :] = f[:, 6] = True  # timing patterns
    return f


@lru_cache(maxsize=1)
def codeword_order_v1() -> NDArray[np.int64]:
    """(21, 21) map from a version-1 symbol's module to the index of the codeword its bit belongs
    to (-1: a function module), following the placement of ISO/IEC 18004 section 7.7.3: two-module
    columns from the right edge, upwards then downwards in turn, skipping the vertical timing
    column, each codeword's eight bits in consecutive free modules. Version 1 has 26 codewords
    (208 modules) and no remainder bits."""
    n = 21
    function = _function_modules_v1()
    order = np.full((n, n), -1, dtype=np.int64)
    bit = 0
    col, upward = n - 1, True
    while col > 0:
        if col == 6:  # the vertical timing pattern takes a whole column
            col -= 1
        rows = range(n - 1, -1, -1) if upward else range(n)
        for r in rows:
            for c in (col, col - 1):
                if not function[r, c]:
                    order[r, c] = bit // 8
                    bit += 1
        col -= 2
        upward = not upward
    assert bit == 208, bit  # 26 codewords x 8 bits: the placement visited every data module once
    return order


#: version 1 at error-correction level H: 26 codewords, 9 data, 17 error correction, of which one
#: guards against misdecoding (ISO/IEC 18004 Table 9, ``p = 1``): up to (17 - 1) / 2 = 8 codewords
#: in error are corrected
V1_H_CORRECTABLE_CODEWORDS = 8


def damage_beyond_capacity(clean: NDArray[np.uint8], printed: NDArray[np.uint8]) -> bool:
    """Whether the printed label's damage exceeds what a version-1 level-H code can correct,
    so no decoder, however good, can read it: more than
    :data:`V1_H_CORRECTABLE_CODEWORDS` codewords with a changed module. (Finder patterns are
    never damaged by :func:`render_label`; format information is duplicated and BCH-protected,
    so it is not counted.)

    :param clean: :func:`qr_modules` of the payload; :param printed: the damaged matrix
        :func:`render_view` returns (both with the quiet zone).
    :raises ValueError: for a symbol that is not version 1 (21 x 21 modules plus quiet zone).
    """
    q = QUIET_MODULES
    a, b = np.asarray(clean)[q:-q, q:-q], np.asarray(printed)[q:-q, q:-q]
    if a.shape != (21, 21) or b.shape != (21, 21):
        raise ConfigError(f"expected version-1 symbols (21 x 21 modules), got {a.shape} and {b.shape}")
    order = codeword_order_v1()
    changed = (a != b) & (order >= 0)
    return int(np.unique(order[changed]).size) > V1_H_CORRECTABLE_CODEWORDS


#: ``t -> (payload or None, conditions)``: what the camera sees at time t
ViewFn = Callable[[float], "tuple[str | None, ViewConditions]"]


class QRScene:
    """The scene ``sim://camera`` renders when attached as ``world.extensions["camera_scene"]``.

    :param view: ``t -> (payload or None, ViewConditions)``; replace it any time (e.g.
        when the simulated subject turns to another object).
    :param hfov_deg: camera horizontal field of view, degrees.
    """

    def __init__(self, view: ViewFn | None = None, hfov_deg: float = 60.0) -> None:
        self.view: ViewFn = view if view is not None else (lambda t: (None, ViewConditions()))
        self.hfov_deg = hfov_deg
        self._buffers = RenderBuffers()

    def attach(self, world: object) -> QRScene:
        """Make ``world``'s fake cameras render this scene; returns ``self``."""
        world.extensions["camera_scene"] = self  # type: ignore[attr-defined]
        return self

    def __call__(self, t: float, rng: np.random.Generator, width: int, height: int) -> NDArray[np.uint8]:
        payload, cond = self.view(t)
        return render_view(payload, cond, rng, width, height, self.hfov_deg, buffers=self._buffers)[0]
