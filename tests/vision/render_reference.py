"""The QR scene's renderer and the decoder cascade's clean-ups as they were before they were
made faster (issue 16 part 6): the reference the fast versions must match bit for bit."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from handctl.sim.qr_scene import ViewConditions, _damage, _homography, _rotation, qr_modules
from handctl.vision.decoders import _wiener_filter


def grey_reference(image: NDArray[np.uint8]) -> NDArray[np.uint8]:
    img = np.asarray(image, dtype=np.uint8)
    if img.ndim == 3:
        img = np.round(img[..., 0] * 0.114 + img[..., 1] * 0.587 + img[..., 2] * 0.299).astype(np.uint8)
    return np.ascontiguousarray(img)


def wiener_deblur_reference(grey: NDArray[np.uint8], sigma_px: float = 2.0, snr: float = 100.0) -> NDArray[np.uint8]:
    g = grey.astype(np.float64)
    mean = g.mean()
    spectrum = np.fft.rfft2(g - mean) * _wiener_filter(g.shape, float(sigma_px), float(snr))
    restored = np.fft.irfft2(spectrum, s=g.shape) + mean
    return np.clip(np.round(restored), 0, 255).astype(np.uint8)


def render_view_reference(payload: str | None, cond: ViewConditions, rng: np.random.Generator, width: int = 640,
                height: int = 480, hfov_deg: float = 60.0,
                supersample: int = 2) -> tuple[NDArray[np.uint8], NDArray[np.uint8] | None]:
    """:func:`render_label`, also returning the printed (damaged) module matrix with its quiet
    zone (``None`` without a payload), so an evaluation can tell which frames no decoder could
    read (:func:`damage_beyond_capacity`). Same random draws as :func:`render_label`."""
    f = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
    modules = None
    scene = np.full((height, width), 0.55, dtype=np.float64)  # a mid-grey table, reflectance 0..1
    # a faint texture on the table, drawn coarse and enlarged (cheap, still seeded)
    coarse = rng.standard_normal((height // 16 + 1, width // 16 + 1))
    scene += 0.02 * np.kron(coarse, np.ones((16, 16)))[:height, :width]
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
                hi_res = np.kron(scene[y0:y1, x0:x1], np.ones((s, s)))
                hi_res = np.where(inside, label, hi_res)
                scene[y0:y1, x0:x1] = hi_res.reshape(y1 - y0, s, x1 - x0, s).mean(axis=(1, 3))
    xs_norm = (np.arange(width) - width / 2.0) / (width / 2.0)
    light = cond.light * (1.0 + cond.light_gradient * xs_norm)[None, :]
    img = scene * light * 255.0
    if cond.blur_px > 0:
        img = ndimage.gaussian_filter(img, cond.blur_px)
    if cond.noise > 0:
        img = img + cond.noise * rng.standard_normal(img.shape, dtype=np.float32)
    grey = np.clip(np.round(img), 0, 255).astype(np.uint8)
    return np.repeat(grey[:, :, None], 3, axis=2), modules
