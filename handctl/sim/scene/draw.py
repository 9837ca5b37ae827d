"""Matplotlib drawings of the scene (needs the ``plot`` extra; imported only by the plot command)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .scene import Scene
from .shapes import Box, Cylinder, Primitive, Sphere

__all__ = ["draw_scene_3d", "palm_corners", "FINGER_COLORS"]

F = NDArray[np.float64]
FINGER_COLORS = {"index": "#1f77b4", "middle": "#2ca02c", "ring": "#9467bd", "thumb": "#d62728"}


def palm_corners(scene: Scene, rot: F, pos: F) -> F:
    """(8, 3) world corners of the palm box."""
    k = scene.kinematics
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64)
    return np.asarray((signs * k.palm_size_m / 2 + k.palm_center_m) @ rot.T + pos)


def _surface(ax: Any, prim: Primitive, color: str) -> None:
    u = np.linspace(0, 2 * np.pi, 28)
    if isinstance(prim, Sphere):
        v = np.linspace(0, np.pi, 14)
        x = prim.radius * np.outer(np.cos(u), np.sin(v))
        y = prim.radius * np.outer(np.sin(u), np.sin(v))
        z = prim.radius * np.outer(np.ones_like(u), np.cos(v))
        c = prim.center
        ax.plot_surface(x + c[0], y + c[1], z + c[2], color=color, alpha=0.35, linewidth=0)
        return
    if isinstance(prim, Cylinder):
        h = np.array([0.0, prim.height])
        pts = np.stack([prim.radius * np.cos(u)[:, None] * np.ones(2), prim.radius * np.sin(u)[:, None] * np.ones(2),
                        np.ones_like(u)[:, None] * h], axis=-1)
    elif isinstance(prim, Box):
        lx, ly, lz = prim.size[0] / 2, prim.size[1] / 2, prim.size[2]
        ring = np.array([[-lx, -ly], [lx, -ly], [lx, ly], [-lx, ly], [-lx, -ly]])
        pts = np.stack([ring[:, 0:1] * np.ones(2), ring[:, 1:2] * np.ones(2), np.ones((5, 1)) * np.array([0.0, lz])],
                       axis=-1)
    else:
        return
    w = pts @ prim.rot.T + prim.pos
    ax.plot_surface(w[..., 0], w[..., 1], w[..., 2], color=color, alpha=0.35, linewidth=0)
    for end in (0, 1):
        ax.plot(w[:, end, 0], w[:, end, 1], w[:, end, 2], color=color, lw=0.8)


def draw_scene_3d(ax: Any, scene: Scene, t: float, *, max_range_m: float = 0.1, title: str = "") -> F:
    """Draw the hand, the sensors' central rays (red to a hit within range, grey
    otherwise) and the objects at time ``t`` on a 3-D axes; returns the hand's points."""
    rot, pos = scene.hand_pose(t)
    q = scene.joint_angles(t)
    frames = scene.kinematics.forward(q)
    for obj in scene.objects:
        for prim in obj.parts:
            _surface(ax, prim, "#ff9f1c")
    pts = [pos]
    for f, name in enumerate(FINGER_COLORS):
        chain = frames.pos[0, f] @ rot.T + pos
        ax.plot(chain[:, 0], chain[:, 1], chain[:, 2], color=FINGER_COLORS[name], lw=3.0, solid_capstyle="round")
        ax.scatter(*chain[-1], color=FINGER_COLORS[name], s=40)
        pts.append(chain)
    c = palm_corners(scene, rot, pos)
    for i in range(8):
        for j in range(i + 1, 8):
            if bin(i ^ j).count("1") == 1:
                ax.plot(*zip(c[i], c[j]), color="0.3", lw=1.2)
    rays = scene.sensor_rays(rot, pos, q)
    dist, _ = scene.cast_sensors(rays)
    o = np.stack([rays.ox[0, :, 0], rays.oy[0, :, 0], rays.oz[0, :, 0]], -1)
    d = np.stack([rays.dx[0, :, 0], rays.dy[0, :, 0], rays.dz[0, :, 0]], -1)
    t_hit = scene.cast(o[:, 0], o[:, 1], o[:, 2], d[:, 0], d[:, 1], d[:, 2])
    for s in range(o.shape[0]):
        seen = dist[0, s] <= max_range_m
        end = o[s] + d[s] * (min(t_hit[s], max_range_m) if seen else max_range_m)
        ax.plot(*zip(o[s], end), color="red" if seen else "0.65", lw=1.0 if seen else 0.6,
                ls="-" if seen else ":")
        if seen and np.isfinite(t_hit[s]) and t_hit[s] <= max_range_m:
            ax.scatter(*end, color="red", s=10)
    pts.append(c)
    ax.set_title(title, fontsize=9)
    return np.vstack([np.atleast_2d(p) for p in pts])
