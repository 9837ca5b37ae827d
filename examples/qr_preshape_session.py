#!/usr/bin/env python3
"""The QR pre-grasp session (thesis section 3.1) on the devices named on the command line.

The camera looks for a QR label; a recognised object pre-shapes the hand for its grip;
the user closes and opens the grip with EMG (one site toggles, two sites close/open) or
with the keyboard EMG simulator (``s`` close, ``a`` open, typed on stdin)::

    python examples/qr_preshape_session.py                                  # all fakes
    python examples/qr_preshape_session.py --hand robolimb+can://pcan/PCAN_USBBUS1 \\
        --camera opencv://0 --trigger keyboard --seconds 120
    python examples/qr_preshape_session.py --hand robolimb+can://pcan/PCAN_USBBUS1 \\
        --camera opencv://0 --emg lsl://MyoEMG?source_id=myo-1234 --sites 0,1

On the fakes (every URL ``sim://...``) the simulated camera shows the keys (QR 4), then
the cup (QR 1), then the plate (QR 8) and the simulated subject's muscle contractions
toggle the grip. Prints the session's events as one JSON object.
"""

from __future__ import annotations

import argparse
import json
import sys

import handctl
from handctl.clock import WallClock
from handctl.grips import load_library
from handctl.grips.session import PreshapeSession
from handctl.triggers import EMGGripTrigger, KeyboardEMGSimulator
from handctl.vision import GripMapping, PregraspSelector, make_decoder


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--hand", default="sim://hand")
    ap.add_argument("--camera", default="sim://camera?width=320&height=240&fps=15")
    ap.add_argument("--emg", default="sim://emg")
    ap.add_argument("--trigger", choices=["emg", "keyboard"], default="emg")
    ap.add_argument("--sites", default="0", help="EMG channel(s): '0' toggles, '0,1' close/open")
    ap.add_argument("--strategy", default="closed_loop", choices=["open_first", "preprocessed", "closed_loop"])
    ap.add_argument("--decoder", default="auto", choices=["auto", "pyzbar", "opencv"])
    ap.add_argument("--seconds", type=float, default=14.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)

    urls = [args.hand, args.camera] + ([args.emg] if args.trigger == "emg" else [])
    kwargs: dict = {}
    clock = WallClock()
    if all(u.startswith("sim://") for u in urls):
        from handctl.sim import SimWorld
        from handctl.sim.qr_scene import QRScene, ViewConditions

        world = SimWorld(seed=args.seed)
        shown = ["4", "1", "8"]  # keys, cup, plate: 4.5 s each, held 0.15 m from the camera
        QRScene(lambda t: (shown[int(t // 4.5) % 3], ViewConditions(distance_m=0.15, yaw_deg=10))).attach(world)
        kwargs, clock = {"world": world}, world.clock
    elif any(u.startswith("sim://") for u in urls):
        print("mix of fakes and real devices: give every device on one clock (all sim:// or none)", file=sys.stderr)
        return 2

    library = load_library()
    selector_decoder = make_decoder(args.decoder)
    with handctl.open_hand(args.hand, **kwargs) as hand, handctl.open_camera(args.camera, **kwargs) as camera:
        emg = handctl.open_emg(args.emg, **kwargs) if args.trigger == "emg" else None
        try:
            if emg is not None:
                trigger: EMGGripTrigger | KeyboardEMGSimulator = EMGGripTrigger(
                    emg, sites=[int(s) for s in args.sites.split(",")])
                trigger.calibrate(rest_s=0.8)
            else:
                print("type s + Enter to close, a + Enter to open", file=sys.stderr)
                trigger = KeyboardEMGSimulator.from_stream(sys.stdin, clock)
            hand.enable()
            session = PreshapeSession(hand, PregraspSelector(camera, selector_decoder, GripMapping.from_library(library)),
                                      trigger, library, clock, strategy=args.strategy)
            session.run_for(args.seconds)
            closure = [round(float(c), 3) for c in hand.read().closure]
        finally:
            if emg is not None:
                emg.close()
    print(json.dumps({"events": [{"t_s": round(e.timestamp, 3), "event": e.kind, "grip": e.grip, "detail": e.detail}
                                 for e in session.events],
                      "final_state": session.state.value, "final_closure": closure}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
