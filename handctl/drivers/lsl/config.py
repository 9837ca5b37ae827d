"""Keeping liblsl on this machine: a configuration with machine resolve scope.

liblsl reads its configuration once, at first use, from the file the ``LSLAPICFG``
environment variable names (then ``./lsl_api.cfg``, ``~/lsl_api/lsl_api.cfg``,
``/etc/lsl_api/lsl_api.cfg``). :data:`MACHINE_ONLY` sends resolver queries to 127.0.0.1
only (``ResolveScope = machine``, multicast TTL 0, IPv4 only, no known peers), so a
benchmark or a test publishes nothing to the LAN. Outlets still listen on every address
(liblsl has no setting for that), but nobody off the machine learns of them.
"""

from __future__ import annotations

import os
import sys
import tempfile

from ...errors import ConfigError

__all__ = ["MACHINE_ONLY", "confine_to_machine"]

MACHINE_ONLY = """\
[ports]
IPv6 = disable

[multicast]
ResolveScope = machine
MachineAddresses = {{127.0.0.1}}
ListenAddress = 127.0.0.1
Interfaces = {{127.0.0.1}}

[lab]
KnownPeers = {{}}
SessionID = {session}

[log]
level = -1
"""


def confine_to_machine(session: str = "handctl-local") -> str:
    """Point ``LSLAPICFG`` at a :data:`MACHINE_ONLY` configuration; returns its path.

    Streams are visible only to processes using the same ``session`` id. Must run before
    pylsl is first imported (child processes inherit the setting).

    :raises ConfigError: pylsl is already imported, so liblsl may have read another configuration.
    """
    if "pylsl" in sys.modules:
        raise ConfigError("pylsl is already imported: liblsl reads its configuration on first use, so confine the "
                          "process to this machine before importing pylsl (or set LSLAPICFG yourself)")
    fd, path = tempfile.mkstemp(prefix="handctl-lsl-", suffix=".cfg")
    with os.fdopen(fd, "w") as f:
        f.write(MACHINE_ONLY.format(session=session))
    os.environ["LSLAPICFG"] = path
    return path
