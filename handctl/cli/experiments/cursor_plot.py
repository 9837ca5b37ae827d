"""``handctl plot cursor``: cursor trace over the targets, band powers, stage timeline."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import ConfigError
from ..common import pyplot

__all__ = ["register_cursor", "plot_cursor"]


def register_cursor(plots: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = plots.add_parser("cursor", help="band-power cursor: trace over the targets, band powers, pipeline stages")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--task", choices=["detergent_1", "shaving_gel", "detergent_2"], default="detergent_2")
    p.add_argument("--out", default="cursor.png", help="output image (PNG, PDF or SVG by suffix)")
    p.add_argument("--json", action="store_true", help="print one JSON object describing the figure")
    p.set_defaults(func=_main)


def plot_cursor(seed: int, task: str, out: str) -> dict[str, Any]:
    """Run one grasp (as ``handctl demo cursor``) and draw it to ``out``."""
    plt = pyplot()
    from matplotlib.patches import Circle
    if Path(out).suffix.lower() not in {".png", ".pdf", ".svg"}:
        raise ConfigError(f"--out {out!r}: the suffix picks the format; use .png, .pdf or .svg")
    import handctl

    from ...cursor.selectors import FourTargetSelector
    from .cursor_trials import TASKS, build_session, frames_array, run_grasp

    session = build_session(seed)
    with handctl.open_hand("sim://hand", world=session.world) as hand:
        row = run_grasp(session, next(t for t in TASKS if t.label == task), hand=hand)
    fr = frames_array(session.controller.frames)
    t0 = session.timeline[0][0]
    fr = fr[fr[:, 0] >= t0]
    sel = session.selector
    assert isinstance(sel, FourTargetSelector)
    lay = sel.layout
    colours = {1: "tab:red", 2: "tab:green", 3: "tab:pink", 4: "black"}
    fig = plt.figure(figsize=(13, 7.5))
    grid = fig.add_gridspec(2, 2, width_ratios=[1, 1.5], height_ratios=[1.4, 1])
    ax = fig.add_subplot(grid[:, 0])
    ax.plot(fr[:, 1], fr[:, 2], lw=0.4, color="0.4", alpha=0.8)
    ax.add_patch(Circle((lay.rest_x, lay.rest_y), lay.rest_radius, fill=False, ls="--", color="tab:blue"))
    ax.text(lay.rest_x, lay.rest_y, "rest", ha="center", va="center", color="tab:blue")
    for tg in lay.targets:
        ax.add_patch(Circle((tg.x, tg.y), tg.radius, alpha=0.35, color=colours[tg.input]))
        ax.text(tg.x, tg.y, f"input {tg.input}", ha="center", va="center", fontsize=9)
    ax.set_aspect("equal")
    ax.set_xlabel("x = 1.75 P1/g1 - 0.75 P2/g2")
    ax.set_ylabel("y = 1.75 P2/g2 - 0.75 P1/g1")
    ax.set_title(f"cursor trace (32 Hz display), seed {seed}")
    bx = fig.add_subplot(grid[0, 1])
    g = session.gains
    bx.plot(fr[:, 0] - t0, fr[:, 3] / g.g1_v2, lw=0.6, label="P1/g1 (80-100 Hz)")
    bx.plot(fr[:, 0] - t0, fr[:, 4] / g.g2_v2, lw=0.6, label="P2/g2 (130-150 Hz)")
    for e in sel.events:
        if e.kind == "activated" and e.t_s >= t0:
            bx.axvline(e.t_s - t0, color=colours.get(e.input, "0.5"), lw=0.8, alpha=0.6)
    bx.set_ylabel("normalised band power")
    bx.legend(loc="upper right", fontsize=8)
    bx.set_title("band powers per 4 Hz update; lines: activated inputs")
    cx = fig.add_subplot(grid[1, 1], sharex=bx)
    stages = session.timeline
    names = [s for _, s in stages]
    order = ["INITIALIZATION", "OBJECT_SELECTION", "INITIAL_REVIEW", "PLANNER_INITIALIZATION", "REFINEMENT",
             "FINAL_REVIEW", "CONFIRMATION", "EXECUTE"]
    ys = [order.index(n) if n in order else len(order) for n in names]
    ts = [t - t0 for t, _ in stages]
    cx.step(ts, ys, where="post", color="tab:purple")
    cx.set_yticks(range(len(order)))
    cx.set_yticklabels([o.lower().replace("_", " ") for o in order], fontsize=8)
    cx.set_xlabel("time since the task began, s")
    cx.set_title(f"pipeline stages: {row['time_s']:.0f} s, {row['inputs']} inputs, {row['timeouts']} time-outs, "
                 f"{row['mistaken_selections']} mistaken")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return {"out": out, "seed": seed, "task": task, "frames": int(fr.shape[0]), "grasp": row,
            "stages": [{"t_s": round(t, 3), "stage": s.lower()} for t, s in ((t - t0, s) for t, s in stages)],
            "activations": int(np.sum([e.kind == "activated" for e in sel.events]))}


def _main(args: argparse.Namespace) -> int:
    from ..common import emit

    result = plot_cursor(args.seed, args.task, args.out)
    emit(args, result, lambda r: f"wrote {r['out']}: {r['frames']} cursor frames, {len(r['stages'])} stage changes")
    return 0
