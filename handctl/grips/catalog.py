"""The grip library shipped with handctl (XML data in ``handctl/grips/library/``)."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from importlib import resources
from pathlib import Path

from ..errors import ConfigError
from .model import Grip
from .xmlio import load_grip

__all__ = ["GripLibrary", "load_library"]


class GripLibrary(Mapping[str, Grip]):
    """Grips by name, in a fixed order (the shipped order, or as given)."""

    def __init__(self, grips: list[Grip] | tuple[Grip, ...]) -> None:
        self._grips: dict[str, Grip] = {}
        for g in grips:
            if g.name in self._grips:
                raise ConfigError(f"two grips are named {g.name!r}")
            self._grips[g.name] = g

    def __getitem__(self, name: str) -> Grip:
        try:
            return self._grips[name]
        except KeyError:
            raise KeyError(f"no grip {name!r}; the library has {', '.join(self._grips)}") from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._grips)

    def __len__(self) -> int:
        return len(self._grips)

    def with_objects(self) -> list[Grip]:
        """The grips with an experiment object (thesis Table 3.1), in QR order."""
        return sorted((g for g in self._grips.values() if g.object),
                      key=lambda g: (int(g.qr_payload) if g.qr_payload.isdigit() else 1 << 30, g.name))


#: shipped order: Table 3.1 by QR code, then the Appendix A variants
_ORDER = ("cylindrical", "lateral", "chuck_closed", "standard_pinch_opened", "mouse", "cover", "index_point",
          "open_palm", "two_finger_trigger", "standard_pinch_closed", "thumb_pinch_opened", "thumb_pinch_closed",
          "standard_tripod_opened", "thumb_tripod_opened", "thumb_tripod_closed")


def load_library(directory: str | Path | None = None) -> GripLibrary:
    """Load every grip directory under ``directory`` (default: the shipped library).

    :raises GripFileError: for an invalid grip file.
    """
    if directory is not None:
        root = Path(directory)
        return GripLibrary([load_grip(d) for d in sorted(root.iterdir()) if d.is_dir()])
    base = resources.files("handctl.grips") / "library"
    names = sorted(entry.name for entry in base.iterdir() if entry.is_dir() and not entry.name.startswith("_"))
    ordered = [n for n in _ORDER if n in names] + [n for n in names if n not in _ORDER]
    return GripLibrary([load_grip(base / n, source=f"handctl/grips/library/{n}") for n in ordered])
