"""Configuration and file models (pydantic 2).

* :class:`BackendConfig` is the base of every backend's options. Unknown options are
  rejected (``extra="forbid"``), so a typo in a URL query never passes silently.
* :class:`VersionedModel` is the base of everything saved as JSON (calibrations, layouts,
  model metadata): it carries ``schema_version`` and loads with errors that name the file
  and the field.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, ClassVar, TypeVar

from pydantic import BaseModel, ConfigDict, ValidationError

from .errors import DataFileError

__all__ = ["BackendConfig", "VersionedModel", "format_validation_error"]

_M = TypeVar("_M", bound="VersionedModel")


def format_validation_error(err: ValidationError) -> str:
    """One line per problem: ``field.path: message (got value)``."""
    lines = []
    for e in err.errors():
        loc = ".".join(str(p) for p in e["loc"]) or "<root>"
        got = e.get("input")
        shown = repr(got) if not isinstance(got, dict) else "{...}"
        if len(shown) > 60:
            shown = shown[:57] + "..."
        lines.append(f"{loc}: {e['msg']} (got {shown})")
    return "; ".join(lines)


class BackendConfig(BaseModel):
    """Base class of backend options; subclasses declare fields with units in their names."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class VersionedModel(BaseModel):
    """A JSON document with a schema version.

    Subclasses set ``SCHEMA`` (a short name) and ``SCHEMA_VERSION``; a file with another
    schema or a newer version is refused with a clear message rather than misread.
    """

    model_config = ConfigDict(extra="forbid")

    SCHEMA: ClassVar[str] = "handctl"
    SCHEMA_VERSION: ClassVar[int] = 1

    schema_name: str = ""
    schema_version: int = 0

    def model_post_init(self, __context: Any) -> None:
        if not self.schema_name:
            self.schema_name = self.SCHEMA
        if not self.schema_version:
            self.schema_version = self.SCHEMA_VERSION

    def to_json(self) -> str:
        return self.model_dump_json(indent=2) + "\n"

    @classmethod
    def from_json(cls: type[_M], text: str | bytes, *, source: str = "<string>") -> _M:
        """Parse ``text``.

        :raises DataFileError: naming ``source`` and the offending field.
        """
        try:
            raw = json.loads(text)
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise DataFileError(f"{source}: not valid JSON ({exc})") from exc
        if not isinstance(raw, dict):
            raise DataFileError(f"{source}: expected a JSON object, got {type(raw).__name__}")
        name = raw.get("schema_name", cls.SCHEMA)
        if name != cls.SCHEMA:
            raise DataFileError(f"{source}: schema_name is {name!r}, expected {cls.SCHEMA!r} for {cls.__name__}")
        version = raw.get("schema_version", cls.SCHEMA_VERSION)
        if not isinstance(version, int) or version < 1 or version > cls.SCHEMA_VERSION:
            raise DataFileError(
                f"{source}: schema_version {version!r} is not supported by this handctl "
                f"({cls.__name__} reads versions 1..{cls.SCHEMA_VERSION}); upgrade handctl or re-create the file"
            )
        try:
            return cls.model_validate(raw)
        except ValidationError as exc:
            raise DataFileError(f"{source}: {format_validation_error(exc)}") from exc

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write atomically (temporary file + rename), so a crash never leaves half a file.

        :raises DataFileError: naming the file when it cannot be written.
        """
        target = Path(path)
        tmp = target.with_name(target.name + ".tmp")
        try:
            tmp.write_text(self.to_json(), encoding="utf-8")
            os.replace(tmp, target)
        except OSError as exc:
            raise DataFileError(f"{target}: cannot write ({exc.strerror or exc})") from exc
        return target

    @classmethod
    def load(cls: type[_M], path: str | os.PathLike[str]) -> _M:
        """Read a file written by :meth:`save`.

        :raises DataFileError: when missing, unreadable or invalid, naming the file.
        """
        p = Path(path)
        try:
            text = p.read_bytes()
        except OSError as exc:
            raise DataFileError(f"{p}: cannot read ({exc.strerror or exc})") from exc
        return cls.from_json(text, source=str(p))
