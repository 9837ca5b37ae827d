"""Which grip a QR payload selects.

A payload comes from whatever is in front of the camera, so it is untrusted input: it is
only ever a key into a validated table. An unknown payload is logged (shortened and
escaped) and ignored.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Iterable, Mapping
from typing import Any, ClassVar

from pydantic import Field, field_validator

from ..config import VersionedModel
from ..errors import ConfigError

__all__ = ["GripMapping", "PAYLOAD_RE"]

log = logging.getLogger(__name__)
#: payloads a mapping may contain: short printable text without control characters
PAYLOAD_RE = re.compile(r"^[\x21-\x7e][\x20-\x7e]{0,63}$")


class GripMapping(VersionedModel):
    """QR payload -> grip name.

    :ivar grips: the table; payloads match :data:`PAYLOAD_RE`, grip names are grip identifiers.
    """

    SCHEMA: ClassVar[str] = "grip_mapping"
    SCHEMA_VERSION: ClassVar[int] = 1

    grips: dict[str, str] = Field(default_factory=dict)

    @field_validator("grips")
    @classmethod
    def _valid(cls, table: dict[str, str]) -> dict[str, str]:
        for payload, grip in table.items():
            if not PAYLOAD_RE.fullmatch(payload):
                raise ValueError(f"payload {payload[:40]!r} must be 1..64 printable ASCII characters")
            if not re.fullmatch(r"[a-z][a-z0-9_]{0,39}", grip):
                raise ValueError(f"grip name {grip[:40]!r} for payload {payload!r} is not a grip identifier")
        return table

    @classmethod
    def from_library(cls, library: Mapping[str, Any] | Iterable[Any]) -> GripMapping:
        """The default table: each grip's own ``qr_payload`` (grips without one are skipped).

        :raises ValueError: when two grips share a payload.
        """
        grips = list(library.values() if isinstance(library, Mapping) else library)
        table: dict[str, str] = {}
        for g in grips:
            if g.qr_payload:
                if g.qr_payload in table:
                    raise ConfigError(f"grips {table[g.qr_payload]!r} and {g.name!r} share the QR payload {g.qr_payload!r}")
                table[g.qr_payload] = g.name
        return cls(grips=table)

    def check_against(self, grip_names: Iterable[str]) -> None:
        """:raises ValueError: when the table names a grip that is not in ``grip_names``."""
        known = set(grip_names)
        missing = sorted(g for g in self.grips.values() if g not in known)
        if missing:
            raise ConfigError(f"the mapping names grips that do not exist: {missing}")

    def lookup(self, payload: str) -> str | None:
        """The grip for ``payload``, or ``None`` (logged) when the payload is unknown."""
        grip = self.grips.get(payload)
        if grip is None:
            log.warning("ignoring unknown QR payload %r", payload[:64])
        return grip
