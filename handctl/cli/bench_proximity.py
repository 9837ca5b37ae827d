"""``handctl bench proximity``: speed of the simulated proximity scene.

``raycast_frames_per_s`` is the rate of complete 16-sensor frames (forward kinematics,
hand pose, every cone ray of every sensor cast against the table and the object, the
minimum per sensor) computed one frame per call along a reach, as the ``sim://proximity``
fake does; ``..._self_occlusion`` adds the hand's own 17 boxes and 4 fingertips.
``fk_frames_per_s`` is single-call forward kinematics of the 16 joints. The ``*_batched``
figures compute many frames per call, as offline data generation can.

Each figure is measured next to a reference in the same run, on the same frames, in CPU
time (``time.process_time``, timed in turns with its reference, best of five rounds: the load of a shared machine varies),
with the ratio: :mod:`~handctl.cli.experiments.raycast_reference` holds the scene's code
as it was before its speed work (``reference_*``: a frame vectorised over its sensors) and
the same rays cast sensor by sensor (``baseline_raycast_frames_per_s``, the per-primitive
loop). ``raycast_identical_to_reference`` says whether every timed frame's distances equal
the reference's bit for bit.

The VL6180X wire figures are the driver's, measured on the simulated I2C bus by
:func:`handctl.cli.experiments.vl6180x_wire.wire_bench_figures` in the same run:
``wire_us_per_frame`` (polled, the default readout) and ``wire_us_per_frame_irq`` (GPIO1
interrupt readiness) next to their targets (5,400 / 3,700 us), the previous procedure
(``wire_us_per_frame_old``) and single shots one sensor after another through the
sensors' public calls (``wire_us_per_frame_single_shot``), with the ratios.
"""

from __future__ import annotations

import argparse
from typing import Any

from .common import add_common, emit, positive_int, progress

__all__ = ["register", "run_bench"]


def register(benches: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = benches.add_parser("proximity", help="ray-cast and forward-kinematics frames per second of the scene")
    add_common(p)
    p.add_argument("--frames", type=positive_int, default=3000, help="frames timed per figure (default 3000)")
    p.set_defaults(func=_main)


def run_bench(seed: int, frames: int, *, show_progress: bool = False) -> dict[str, Any]:
    """The scene's figures, then the VL6180X driver's bus cost on the simulated I2C bus."""
    from .experiments.raycast_bench import raycast_figures
    from .experiments.vl6180x_wire import wire_bench_figures

    bar = (lambda items, total, label: progress(items, total, label)) if show_progress else None
    result = raycast_figures(seed, frames, progress=bar)
    result.update(wire_bench_figures(seed))
    return result


def _text(r: dict[str, Any]) -> str:
    return "\n".join([
        f"scene ray casting: {r['sensors']} sensors x {r['rays_per_sensor']} rays ({r['cone_angle_deg']:g} deg cones)",
        f"  one frame per call : {r['raycast_frames_per_s']:10.0f} frames/s ({r['raycast_us_per_frame']:.0f} us/frame; "
        f"target {r['target_raycast_frames_per_s']:.0f})",
        f"    reference        : {r['reference_raycast_frames_per_s']:10.0f} frames/s (the code before the speed work; "
        f"{r['raycast_speedup_vs_reference']:.2f}x)",
        f"    sensor by sensor : {r['baseline_raycast_frames_per_s']:10.0f} frames/s (the per-primitive loop; "
        f"{r['raycast_speedup_vs_baseline']:.2f}x)",
        f"  + hand occluding   : {r['raycast_frames_per_s_self_occlusion']:10.0f} frames/s (Scene(self_occlusion=True); "
        f"reference {r['reference_raycast_frames_per_s_self_occlusion']:.0f})",
        f"  batched ({r['batch']})    : {r['raycast_frames_per_s_batched']:10.0f} frames/s "
        f"(target {r['target_raycast_frames_per_s_batched']:.0f}; reference "
        f"{r['reference_raycast_frames_per_s_batched']:.0f}, {r['raycast_speedup_vs_reference_batched']:.2f}x)",
        f"  distances bit-identical to the reference: {'yes' if r['raycast_identical_to_reference'] else 'NO'} "
        f"(CPU time; each figure timed in turns with its reference)",
        f"forward kinematics : {r['fk_frames_per_s']:10.0f} frames/s one per call (reference "
        f"{r['reference_fk_frames_per_s']:.0f}, {r['fk_speedup_vs_reference']:.2f}x), "
        f"{r['fk_frames_per_s_batched']:.0f} batched (reference {r['reference_fk_frames_per_s_batched']:.0f})",
        f"VL6180X x16 on the simulated I2C bus at {r['wire_bus_hz'] / 1e3:.0f} kHz (us of wire per frame):",
        f"  continuous, polled : {r['wire_us_per_frame']:10.0f} us, {r['transactions_per_frame']:.0f} transactions "
        f"(target <= {r['wire_target_us_per_frame']:.0f})",
        f"  continuous, GPIO1  : {r['wire_us_per_frame_irq']:10.0f} us, {r['transactions_per_frame_irq']:.0f} transactions "
        f"(target <= {r['wire_target_us_per_frame_irq']:.0f})",
        f"  previous procedure : {r['wire_us_per_frame_old']:10.0f} us, {r['transactions_per_frame_old']:.0f} transactions "
        f"({r['wire_ratio_old_to_new']:.2f}x polled, {r['wire_ratio_old_to_irq']:.2f}x GPIO1)",
        f"  single shot, 1 by 1: {r['wire_us_per_frame_single_shot']:10.0f} us, "
        f"{r['transactions_per_frame_single_shot']:.0f} transactions ({r['wire_ratio_single_shot_to_new']:.2f}x polled; "
        f"a frame every {r['wire_frame_period_ms_single_shot']:.0f} ms instead of {r['wire_frame_period_ms']:.0f})",
        f"  behind 2 TCA9548As : {r['wire_us_per_frame_mux']:10.0f} us polled, {r['wire_us_per_frame_mux_irq']:.0f} GPIO1, "
        f"{r['wire_us_per_frame_mux_old']:.0f} previous",
    ])


def _main(args: argparse.Namespace) -> int:
    emit(args, run_bench(args.seed, args.frames, show_progress=not args.json), _text)
    return 0
