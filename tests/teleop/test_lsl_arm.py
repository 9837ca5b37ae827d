"""``lsl-arm://`` against the real liblsl, confined to this machine's loopback.

The child process gets an ``LSLAPICFG`` file before liblsl starts: resolve scope
``machine``, IPv4 only, sockets bound to loopback, loopback as the only multicast/peer
address, so no packet leaves the host. A real ``StreamInlet`` (the consumer an external robot controller would run)
resolves the outlet by its source id and receives exactly the published set-points.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytest.importorskip("pylsl")

LSLAPICFG = """\
[ports]
IPv6 = disable
[multicast]
ResolveScope = machine
ListenAddress = 127.0.0.1
MachineAddresses = {127.0.0.1}
LinkAddresses = {}
SiteAddresses = {}
OrganizationAddresses = {}
GlobalAddresses = {}
[lab]
KnownPeers = {127.0.0.1}
SessionID = handctl-teleop-test
"""

CHILD = textwrap.dedent("""
    import json, sys
    import numpy as np
    import pylsl
    import handctl
    from handctl.clock import SimClock

    clock = SimClock()
    arm = handctl.open("lsl-arm://handctl-test-arm?source_id=teleop-test-arm-42&watchdog_s=0.5", clock=clock)
    found = pylsl.resolve_byprop("source_id", "teleop-test-arm-42", 1, 5.0)
    assert found, "no stream with that source id on loopback"
    info = found[0]
    inlet = pylsl.StreamInlet(info)
    inlet.open_stream(5.0)
    arm.enable()
    sent = [([0.5, 0.1 * i, 0.3], [0.0, 0.0, 0.0, 1.0]) for i in range(3)]
    for p, q in sent:
        arm.set_cartesian_target(p, q)
        clock.advance(0.05)
    try:
        arm.set_cartesian_target([5.0, 0.0, 0.3], [0, 0, 0, 1])
        refused = False
    except handctl.errors.CommandRangeError:
        refused = True
    clock.advance(1.0)          # silent longer than the watchdog
    state = arm.read()
    got = []
    for _ in range(50):
        sample, ts = inlet.pull_sample(timeout=1.0)
        if sample is None:
            break
        got.append(sample)
        if len(got) == 4:
            break
    arm.close()
    print(json.dumps({"name": info.name(), "type": info.type(), "channels": info.channel_count(),
                      "samples": got, "refused": refused, "enabled": state.enabled,
                      "faults": [f.kind.value for f in state.faults]}))
""")


def test_real_inlet_receives_set_points_and_the_watchdog_hold(tmp_path: Path) -> None:
    cfg = tmp_path / "lsl_api.cfg"
    cfg.write_text(LSLAPICFG)
    env = {**os.environ, "LSLAPICFG": str(cfg)}
    # liblsl falls back to its LAN-wide defaults on a config it cannot parse; make sure it
    # took ours (creating a StreamInfo loads the config and touches no network) first
    probe = subprocess.run([sys.executable, "-c", "import pylsl; pylsl.StreamInfo('probe', 'x', 1, 0, 'float32', 'p')"],
                           capture_output=True, text=True, timeout=60, env=env)
    assert f"Configuration loaded from {cfg}" in probe.stderr, probe.stderr
    out = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=60, env=env)
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout.strip().splitlines()[-1])
    assert (r["name"], r["type"], r["channels"]) == ("handctl-test-arm", "ArmTarget", 8)
    assert r["refused"]
    samples = r["samples"]
    assert len(samples) == 4
    for i in range(3):  # the three set-points, enabled
        assert samples[i] == pytest.approx([0.5, 0.1 * i, 0.3, 0.0, 0.0, 0.0, 1.0, 1.0])
    # then the watchdog's hold: the last set-point again with enabled = 0
    assert samples[3] == pytest.approx([0.5, 0.2, 0.3, 0.0, 0.0, 0.0, 1.0, 0.0])
    assert r["enabled"] is False and r["faults"] == ["watchdog"]
