"""``handctl plot scene``: look at a reach-to-grasp in the simulated scene (needs ``handctl[plot]``)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError, DataFileError
from .common import emit, pyplot

__all__ = ["register", "build_trial"]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    parser = sub.add_parser("plot", help="draw figures (needs the plot extra)")
    plots = parser.add_subparsers(dest="plot", metavar="NAME", required=True)
    p = plots.add_parser("scene", help="hand, sensor rays and hits, and the object at instants of a reach")
    p.add_argument("--object", default="cylinder:d=50,h=120", help="object spec, e.g. sphere:d=50 or MC or jar")
    p.add_argument("--posture", default="power", choices=["power", "precision", "lateral"])
    p.add_argument("--seed", type=int, default=0, help="random seed of the subjects (default 0)")
    p.add_argument("--subject", type=int, default=0, help="which simulated subject reaches (default 0)")
    p.add_argument("--trial", type=int, default=0, help="trial number of that subject (default 0)")
    p.add_argument("--out", default="scene.png", help="output image (PNG, PDF or SVG by suffix)")
    p.add_argument("--json", action="store_true", help="print one JSON object describing the figure")
    p.set_defaults(func=_scene)
    from .experiments.cursor_plot import register_cursor

    register_cursor(plots)  # handctl plot cursor

    q = plots.add_parser("p2gi", help="P2GI's point cloud, axes, estimates and planned contacts over a reach")
    q.add_argument("--object", default="MC", help="object spec, e.g. MC, jar or 'cylinder:d=30,h=100,tilt=10'")
    q.add_argument("--posture", default="power", choices=["power", "precision", "lateral"])
    q.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    q.add_argument("--subject", type=int, default=1, help="simulated subject (default 1)")
    q.add_argument("--out", default="p2gi.png", help="output image (PNG, PDF or SVG by suffix)")
    q.add_argument("--json", action="store_true", help="print one JSON object describing the figure")
    q.set_defaults(func=_p2gi)

    tp = plots.add_parser("teleop", help="decoded vs true wrist trajectory and grasp force of the teleoperation demo")
    tp.add_argument("--seed", type=int, default=0, help="random seed of the demo (default 0)")
    tp.add_argument("--subject", type=int, default=0, help="simulated subject (default 0)")
    tp.add_argument("--out", default="teleop.png", help="output image (PNG, PDF or SVG by suffix)")
    tp.add_argument("--json", action="store_true", help="print one JSON object describing the figure")
    tp.set_defaults(func=_teleop)


def build_trial(spec: str, posture: str, seed: int, subject: int = 0, trial: int = 0) -> tuple[Any, Any]:
    """A scene holding ``spec`` on a table at z = 0 and a planned trial playing in it."""
    from ..sim import SimWorld
    from ..sim.scene import GraspPosture, Scene, SubjectStyle, parse_object, plan_reach

    obj = parse_object(spec)
    scene = Scene([obj], table_z=0.0).attach(SimWorld(seed=seed))
    tr = plan_reach(obj, GraspPosture(posture), style=SubjectStyle.draw(subject, trial, seed=seed))
    tr.play(scene)
    return scene, tr


def _scene(args: argparse.Namespace) -> int:
    plt = pyplot()
    from ..sim.scene.draw import draw_scene_3d
    from .common import emit

    suffix = Path(args.out).suffix.lower()
    if suffix not in {".png", ".pdf", ".svg"}:  # refuse before minutes of drawing, not inside savefig
        raise ConfigError(f"--out {args.out!r}: the suffix picks the format; use .png, .pdf or .svg")
    try:
        scene, tr = build_trial(args.object, args.posture, args.seed, args.subject, args.trial)
    except ValueError as exc:
        raise ConfigError(str(exc)) from exc
    end = tr.close_start_s + tr.close_s
    instants = [(tr.t0 + 0.35 * tr.reach_s, "35 % of reach"), (tr.t0 + tr.reach_s * 2 / 3, "2/3: max aperture"),
                (tr.close_start_s + 0.4 * tr.close_s, "closing"), (end, "grasp")]
    fig = plt.figure(figsize=(16, 8.4))
    grid = fig.add_gridspec(2, 4, height_ratios=[1.5, 1.0], hspace=0.08, wspace=0.0)
    obj_pts = np.vstack([scene.objects[0].grasp_center[None, :]] +
                        [np.vstack([p.center, p.pos]) for p in scene.objects[0].parts])
    for i, (t, label) in enumerate(instants):
        ax = fig.add_subplot(grid[0, i], projection="3d")
        hand = draw_scene_3d(ax, scene, t, title=f"t = {t:.2f} s ({label})")
        if i == 0:
            from matplotlib.lines import Line2D

            from ..sim.scene.draw import FINGER_COLORS

            handles = [Line2D([], [], color=c, lw=3, label=n) for n, c in FINGER_COLORS.items()]
            handles += [Line2D([], [], color="0.3", lw=1.2, label="palm"),
                        Line2D([], [], color="red", lw=1, label="ray to a hit"),
                        Line2D([], [], color="0.65", lw=0.6, ls=":", label="ray, nothing in range")]
            ax.legend(handles=handles, fontsize=7, loc="upper left", frameon=False)
        # each panel frames the hand and the object at that instant
        allp = np.vstack([hand, obj_pts])
        lo, hi = allp.min(0) - 0.02, allp.max(0) + 0.02
        span = float(max((hi - lo).max(), 0.15))
        mid = (lo + hi) / 2
        ax.set_xlim(mid[0] - span / 2, mid[0] + span / 2)
        ax.set_ylim(mid[1] - span / 2, mid[1] + span / 2)
        ax.set_zlim(max(scene.table_z, mid[2] - span / 2), max(scene.table_z, mid[2] - span / 2) + span)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=24, azim=-60)
        ax.set_xlabel("x (m)", fontsize=7)
        ax.set_ylabel("y (m)", fontsize=7)
        ax.set_zlabel("z (m)", fontsize=7)
        ax.tick_params(labelsize=6)
        xx, yy = np.meshgrid([mid[0] - span / 2, mid[0] + span / 2], [mid[1] - span / 2, mid[1] + span / 2])
        ax.plot_surface(xx, yy, np.full_like(xx, scene.table_z), color="0.85", alpha=0.3, linewidth=0)
    times = np.linspace(tr.t0, end + tr.hold_s, 240)
    dist = np.array([scene.true_distances(t) for t in times]) * 1e3
    ax2 = fig.add_subplot(grid[1, :])
    names = scene.sensor_names
    cmap = plt.get_cmap("tab20")
    for s in range(dist.shape[1]):
        shown = np.where(dist[:, s] <= 100.0, dist[:, s], np.nan)
        ax2.plot(times, shown, color=cmap(s % 20), lw=1.3, label=names[s])
    for t, _ in instants:
        ax2.axvline(t, color="0.5", lw=0.8, ls="--")
    ax2.axvspan(tr.close_start_s, end, color="0.9", zorder=0)
    ax2.set_xlim(times[0], times[-1])
    ax2.set_ylim(0, 105)
    ax2.set_xlabel("time (s); shaded: fingers closing")
    ax2.set_ylabel("true distance (mm)\nwithin 100 mm range")
    ax2.legend(ncol=8, fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.28), frameon=False)
    fig.suptitle(f"{args.posture} grasp of {args.object}  (seed {args.seed}, subject {args.subject}, trial "
                 f"{args.trial}): {len(tr.contacts)} contacts; red = sensor ray hitting within 100 mm", fontsize=11)
    try:
        fig.savefig(args.out, dpi=110, bbox_inches="tight")
    except OSError as exc:
        raise DataFileError(f"{args.out}: cannot write ({exc.strerror or exc})") from exc
    finally:
        plt.close(fig)
    emit(args, {"out": args.out, "object": args.object, "posture": args.posture, "seed": args.seed,
                "contacts": [{"finger": c.finger, "frame": c.frame, "point_m": c.point_m} for c in tr.contacts],
                "instants_s": [t for t, _ in instants]},
         lambda r: f"wrote {r['out']} ({len(r['contacts'])} contacts)")
    return 0


def _p2gi(args: argparse.Namespace) -> int:
    """P2GI's point cloud, principal axes, estimates and planned contacts over one reach."""
    plt = pyplot()
    from .experiments.p2gi_plot import draw_p2gi

    if Path(args.out).suffix.lower() not in {".png", ".pdf", ".svg"}:
        raise ConfigError(f"--out {args.out!r}: the suffix picks the format; use .png, .pdf or .svg")
    try:
        result = draw_p2gi(plt, args.object, args.posture, args.seed, args.subject, args.out)
    except OSError as exc:
        raise DataFileError(f"{args.out}: cannot write ({exc.strerror or exc})") from exc
    emit(args, result, lambda r: f"wrote {r['out']} (task success {r['success']})")
    return 0


def _teleop(args: argparse.Namespace) -> int:
    """Decoded (20 Hz) vs true wrist position per axis, the arm's path, and the grasp force."""
    plt = pyplot()
    from .experiments.teleop_demo import run_demo

    if Path(args.out).suffix.lower() not in {".png", ".pdf", ".svg"}:
        raise ConfigError(f"--out {args.out!r}: the suffix picks the format; use .png, .pdf or .svg")
    r = run_demo(args.seed, args.subject)
    tr = r["trajectory"]
    fig, axes = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    for i, name in enumerate("xyz"):
        ax = axes[i]
        ax.plot(tr["t_s"], tr["true_m"][:, i], color="k", lw=1.5, label="subject (true, mapped 1:1)")
        ax.plot(tr["t_s"], tr["decoded_m"][:, i], color="tab:orange", lw=0.8, alpha=0.8, label="decoded (20 Hz)")
        ax.plot(tr["set_t_s"], tr["arm_m"][:, i], color="tab:blue", lw=1.2, label="sim://arm (1 kHz, rate-limited)")
        ax.set_ylabel(f"{name} (m)")
    axes[2].axhline(tr["table_z_m"], color="0.4", ls="--", lw=0.8, label="table (virtual wall)")
    axes[0].legend(fontsize=8, loc="upper right", ncol=2)
    axes[2].legend(fontsize=8, loc="upper right")
    ax = axes[3]
    ax.plot(tr["t_s"], tr["true_force_n"], color="k", lw=1.5, label="FSR ball (true)")
    ax.plot(tr["t_s"], tr["decoded_force_n"], color="tab:orange", lw=0.8, label="decoded")
    for e in r["events"]:
        ax.axvline(e["t_s"], color="tab:green" if e["event"] == "grasp" else "tab:red", lw=1, ls=":")
    ax.set_ylabel("grasp force (N)")
    ax.set_xlabel("time (s); dotted: grasp (green) and release (red) of the hand")
    ax.legend(fontsize=8, loc="upper right")
    fig.suptitle(f"EMG teleoperation, seed {args.seed}, subject {args.subject}: position RMSE "
                 f"{100 * r['position_rmse_m']:.1f} cm, wall violations {r['wall_violations']}", fontsize=11)
    try:
        fig.savefig(args.out, dpi=110, bbox_inches="tight")
    except OSError as exc:
        raise DataFileError(f"{args.out}: cannot write ({exc.strerror or exc})") from exc
    finally:
        plt.close(fig)
    emit(args, {"out": args.out, "seed": args.seed, "subject": args.subject, "position_rmse_m": r["position_rmse_m"],
                "events": r["events"], "wall_violations": r["wall_violations"]},
         lambda d: f"wrote {d['out']} (position RMSE {100 * d['position_rmse_m']:.1f} cm)")
    return 0
