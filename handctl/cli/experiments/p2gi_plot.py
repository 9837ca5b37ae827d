"""``handctl plot p2gi``: what P2GI saw and planned over one closed-loop reach."""

from __future__ import annotations

from typing import Any

import numpy as np

from ...p2gi import P2GIController, cloud_pca, load_baseline
from ...p2gi.segment import object_mask
from .p2gi_sim import reach_for, run_trial

__all__ = ["draw_p2gi"]


def draw_p2gi(plt: Any, spec: str, posture: str, seed: int, subject: int, out: str) -> dict[str, Any]:
    """Run one trial with the baseline decoders and draw it to ``out``; returns a summary.

    Left: the map in the hand frame at the last decision taken while the fingers moved
    (object points, points the support rule cut as a support or strays, floor, stored points
    now outside the graspable space, points rejected on the way in), the principal axes of
    the object points (2 sd), the tracked centre with a ball of the
    estimated size, the planned contacts and the true grasp centre. Right: the posture
    probabilities and the grasp phase, the estimated and true size over the reach.
    """
    views: dict[float, Any] = {}

    def keep(ctl: P2GIController) -> None:
        rec = ctl.records[-1]
        if (rec.moving or not views) and ctl.last_pose is not None:
            from ...hands.frames import matrix_from_quat

            pose = ctl.last_pose  # not a new read: that would change the trial
            v = ctl.map.view(pose)
            rot = matrix_from_quat(pose.orientation_xyzw)
            rej = (ctl.map.rejected_world_m - pose.position_m) @ rot
            cut = object_mask(v.object_hand_m, rot[2], ctl.support_rule)
            views.clear()
            views[rec.t] = (v.object_hand_m[cut], v.floor_hand_m, np.vstack([v.outside_hand_m, rej]),
                            v.object_hand_m[~cut])

    r = run_trial(spec, posture, load_baseline(), subject=subject, trial=0, seed=seed, on_step=keep)
    _, reach = reach_for(spec, r.posture.value, subject, 0, seed)
    t_view = next(iter(views))
    k = next(i for i, x in enumerate(r.records) if x.t == t_view)
    rec = r.records[k]
    obj_pts, floor, rejected, support = views[t_view]
    fig = plt.figure(figsize=(14, 6.5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    for pts, col, mark, label in ((obj_pts, "tab:blue", "o", "object"), (support, "tab:orange", "o", "support (cut)"),
                                  (floor, "tab:brown", "o", "floor"),
                                  (rejected, "0.6", "x", "rejected / outside graspable space")):
        if len(pts):
            ax.scatter(*(1e3 * pts).T, s=6, c=col, marker=mark, label=f"{label} ({len(pts)})")
    if len(obj_pts) >= 2:
        centre, vecs, sds = cloud_pca(obj_pts)
        for v, sd, col in zip(vecs, sds, ("r", "g", "b"), strict=True):
            ax.plot(*np.stack([centre, centre + 2 * sd * v]).T, color=col, lw=2)
    c = 1e3 * rec.centre_hand_m
    ax.scatter(*c, s=80, c="red", marker="*", label=f"tracked centre, size {1e3 * rec.size_m:.0f} mm")
    u, v = np.mgrid[0:2 * np.pi:16j, 0:np.pi:8j]
    rad = 500 * rec.size_m
    ax.plot_wireframe(c[0] + rad * np.cos(u) * np.sin(v), c[1] + rad * np.sin(u) * np.sin(v), c[2] + rad * np.cos(v),
                      color="red", lw=0.4, alpha=0.5)
    cp = 1e3 * rec.plan.contacts_hand_m
    ok = np.isfinite(cp[:, 0])
    if ok.any():
        ax.scatter(*cp[ok].T, s=40, c="tab:green", marker="o", label="planned contacts")
    ax.scatter(*r.centre_true_hand_mm[k], s=80, c="k", marker="+", label="true grasp centre")
    ax.set_xlabel("x palmar (mm)")
    ax.set_ylabel("y radial (mm)")
    ax.set_zlabel("z distal (mm)")
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title(f"hand frame, t = {rec.t:.2f} s", fontsize=9)
    t = np.array([x.t for x in r.records])
    ax2 = fig.add_subplot(2, 2, 2)
    probs = np.array([x.probabilities for x in r.records])
    for i, name in enumerate(("power", "precision", "lateral")):
        ax2.plot(t, probs[:, i], label=name)
    ax2.plot(t, [x.phase for x in r.records], "k--", label="grasp phase")
    ax2.axvspan(reach.close_start_s, t[-1], color="0.92", zorder=0)
    ax2.set_ylabel("posture probability")
    ax2.legend(fontsize=7, ncol=4)
    ax3 = fig.add_subplot(2, 2, 4)
    ax3.plot(t, [1e3 * x.size_m for x in r.records], label="tracked size (mm)")
    ax3.axhline(r.size_true_mm, color="k", ls=":", label="true size (mm)")
    ax3.plot(t, [x.n_points for x in r.records], color="0.5", label="object points")
    ax3.set_xlabel("time (s); shaded: the subject contracts")
    ax3.legend(fontsize=7)
    last = r.records[-1]
    fig.suptitle(f"P2GI on {spec}, intended {r.posture.value}: executed {last.posture.value}, "
                 f"task success {r.success}", fontsize=11)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return {"out": out, "object": spec, "posture": r.posture.value, "seed": seed, "success": r.success,
            "executed": last.posture.value, "size_mm": 1e3 * last.size_m, "size_true_mm": r.size_true_mm,
            "object_points": len(obj_pts), "floor_points": len(floor), "rejected_points": len(rejected)}
