"""Read and write grip XML with :mod:`defusedxml` (no DTDs, entities or external references).

A **step file** holds the timed commands of one step (pre-shape, close, open or click)::

    <?xml version="1.0" encoding="utf-8"?>
    <Pregrasp version="1">
      <Digit1 iState="1" iVelocity="297" iStartTime="0" iSendTime="495"/>
      <Digit6 iState="1" iVelocity="297" iStartTime="0" iSendTime="1296"/>
    </Pregrasp>

The bare form of the thesis (``DigitN`` elements with no root, or a single one) is
accepted too. A **grip** is a directory: ``grip.xml`` (the manifest: name, title,
category, object, QR payload) beside ``preshape.xml``, ``close.xml``, ``open.xml`` and, for
a triple-step grip, ``click.xml``. Any invalid input raises :class:`GripFileError` naming
the file, line, element and field; no input can make the parser expand entities, fetch a
URL or read more than :data:`MAX_FILE_BYTES`.
"""

from __future__ import annotations

import re
import sys
import xml.sax
import xml.sax.handler
from collections.abc import Mapping
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import defusedxml
import defusedxml.sax
from pydantic import ValidationError

from ..errors import DataFileError
from .model import STEP_NAMES, DigitCommand, Grip, GripStep
from .timing import DIGITS

if sys.version_info >= (3, 11):
    from importlib.resources.abc import Traversable
else:  # Python 3.10; importlib.abc's alias is deprecated from 3.12 on
    from importlib.abc import Traversable

__all__ = [
    "GripFileError", "MAX_FILE_BYTES", "parse_step", "parse_manifest", "load_step", "load_grip",
    "write_step", "write_manifest", "grip_files", "save_grip", "save_step",
]

#: a step file of 64 commands is about 5 kB; anything far larger is not a grip file
MAX_FILE_BYTES = 256 * 1024
MANIFEST = "grip.xml"
STEP_ROOT, MANIFEST_ROOT = "Pregrasp", "Grip"
_DIGIT_RE = re.compile(r"^Digit(\d{1,6})$")
_INT_RE = re.compile(r"^\s*[+-]?\d{1,9}\s*$")
_FIRST_TAG_RE = re.compile(r"<\s*([A-Za-z_][\w.:-]*)")
_DECL_RE = re.compile(r"^\ufeff?\s*<\?xml[^>]*\?>")
#: XML attribute <-> DigitCommand field
_ATTRS = {"iState": "state", "iVelocity": "velocity", "iStartTime": "start_ms", "iSendTime": "send_ms"}
_FIELDS = {v: k for k, v in _ATTRS.items()}
_MANIFEST_ATTRS = {"name": "name", "title": "title", "category": "category", "taxonomy": "taxonomy",
                   "object": "object", "qr": "qr_payload", "version": None}


class GripFileError(DataFileError):
    """An invalid grip file.

    :ivar file: the file (or ``"<string>"``). :ivar line: 1-based line, or ``None``.
    :ivar element: the XML element, or ``None``. :ivar field: the attribute or model
        field, or ``None``.
    """

    def __init__(self, message: str, *, file: str, line: int | None = None, element: str | None = None,
                 field: str | None = None) -> None:
        self.file, self.line, self.element, self.field, self.reason = file, line, element, field, message
        where = file + (f":{line}" if line is not None else "")
        what = " ".join(p for p in (f"<{element}>" if element else "", f"field {field!r}" if field else "") if p)
        super().__init__(f"{where}: {what + ': ' if what else ''}{message}")


def _pydantic_reason(exc: ValidationError) -> tuple[str | None, str]:
    err = exc.errors()[0]
    loc = [str(p) for p in err["loc"]]
    msg = err["msg"].removeprefix("Value error, ")
    return (loc[-1] if loc else None), msg


class _Handler(xml.sax.handler.ContentHandler):
    """Collects elements with their line numbers; structure is checked as they arrive."""

    def __init__(self, source: str, root: str) -> None:
        super().__init__()
        self.source, self.root_name = source, root
        self.depth = 0
        self.root_attrs: dict[str, str] = {}
        self.root_line = 1
        self.children: list[tuple[str, int, dict[str, str]]] = []
        self._locator: Any = None

    def setDocumentLocator(self, locator: Any) -> None:
        self._locator = locator

    def line(self) -> int | None:
        return int(self._locator.getLineNumber()) if self._locator is not None else None

    def fail(self, message: str, element: str | None = None, field: str | None = None) -> None:
        raise GripFileError(message, file=self.source, line=self.line(), element=element, field=field)

    def startElement(self, name: str, attrs: Any) -> None:
        values = {k: attrs.getValue(k) for k in attrs.getNames()}
        if self.depth == 0:
            if name != self.root_name:
                self.fail(f"expected root element <{self.root_name}>, got <{name}>", name)
            self.root_attrs, self.root_line = values, self.line() or 1
        elif self.depth == 1 and self.root_name == STEP_ROOT:
            self.children.append((name, self.line() or 0, values))
        else:
            self.fail("unexpected nested element", name)
        self.depth += 1

    def endElement(self, name: str) -> None:
        self.depth -= 1

    def characters(self, content: str) -> None:
        if content.strip():
            self.fail(f"unexpected text {content.strip()[:20]!r}", None)


def _read_limited(path: Path | Traversable, source: str) -> bytes:
    try:
        if isinstance(path, Path):
            with path.open("rb") as fh:
                data = fh.read(MAX_FILE_BYTES + 1)
        else:
            data = path.read_bytes()
    except OSError as exc:
        raise GripFileError(f"cannot read: {exc.strerror or exc}", file=source) from exc
    if len(data) > MAX_FILE_BYTES:
        raise GripFileError(f"file is larger than {MAX_FILE_BYTES} bytes; not a grip file", file=source)
    return data


def _sax(data: bytes | str, source: str, root: str) -> _Handler:
    if isinstance(data, str):
        data = data.encode("utf-8")
    if len(data) > MAX_FILE_BYTES:
        raise GripFileError(f"input is larger than {MAX_FILE_BYTES} bytes; not a grip file", file=source)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise GripFileError(f"not UTF-8 text (byte {exc.start})", file=source) from exc
    if root == STEP_ROOT:
        # The bare form (DigitN elements without a root) is not one XML document: wrap it,
        # on the same line as its first element so line numbers stay those of the file.
        body = _DECL_RE.sub(lambda m: "\n" * m.group(0).count("\n"), text, count=1)
        first = _FIRST_TAG_RE.search(re.sub(r"<!--.*?-->", "", body, flags=re.S))
        if first is not None and _DIGIT_RE.match(first.group(1)):
            text = f"<{STEP_ROOT}>{body}</{STEP_ROOT}>"
    handler = _Handler(source, root)
    try:
        defusedxml.sax.parseString(text.encode("utf-8"), handler, forbid_dtd=True, forbid_entities=True,
                                   forbid_external=True)
    except GripFileError:
        raise
    except defusedxml.DefusedXmlException as exc:
        raise GripFileError(f"forbidden XML construct ({type(exc).__name__}): DTDs, entities and external "
                            "references are not allowed in grip files", file=source, line=handler.line(),
                            element="!DOCTYPE") from None
    except xml.sax.SAXParseException as exc:
        raise GripFileError(f"malformed XML: {exc.getMessage()}", file=source, line=exc.getLineNumber()) from None
    return handler


def _int_attr(h: _Handler, element: str, line: int, attr: str, value: str) -> int:
    if not _INT_RE.fullmatch(value):
        raise GripFileError(f"expected an integer, got {value[:40]!r}", file=h.source, line=line, element=element,
                            field=attr)
    return int(value)


def parse_step(data: bytes | str, source: str = "<string>") -> GripStep:
    """Parse one step file (root ``<Pregrasp>`` or the bare ``DigitN`` form).

    :raises GripFileError: naming ``source``, line, element and field.
    """
    h = _sax(data, source, STEP_ROOT)
    for key, value in h.root_attrs.items():
        if key == "version":
            if value.strip() != "1":
                raise GripFileError(f"unsupported version {value[:20]!r} (this reader knows 1)", file=source,
                                    line=h.root_line, element=STEP_ROOT, field="version")
        elif key != "name":
            raise GripFileError("unknown attribute", file=source, line=h.root_line, element=STEP_ROOT, field=key)
    commands = []
    for element, line, attrs in h.children:
        m = _DIGIT_RE.match(element)
        if m is None:
            raise GripFileError("expected a DigitN element (N = 1..6)", file=source, line=line, element=element)
        digit = int(m.group(1))
        if not 1 <= digit <= len(DIGITS):
            raise GripFileError(f"digit {digit} does not exist; digits are 1..{len(DIGITS)} "
                                f"({', '.join(DIGITS)})", file=source, line=line, element=element, field="digit")
        unknown = sorted(set(attrs) - set(_ATTRS))
        if unknown:
            raise GripFileError(f"unknown attribute (expected {', '.join(_ATTRS)})", file=source, line=line,
                                element=element, field=unknown[0])
        missing = [a for a in _ATTRS if a not in attrs]
        if missing:
            raise GripFileError("required attribute is missing", file=source, line=line, element=element,
                                field=missing[0])
        values = {_ATTRS[a]: _int_attr(h, element, line, a, attrs[a]) for a in _ATTRS}
        try:
            commands.append(DigitCommand.model_validate({"digit": digit, **values}))
        except ValidationError as exc:
            fld, msg = _pydantic_reason(exc)
            if fld is None:  # a rule across fields: name the field the message is about
                fld = next((f for f in _FIELDS if msg.startswith(f)), None)
            raise GripFileError(msg, file=source, line=line, element=element, field=_FIELDS.get(fld or "", fld)) from None
    try:
        return GripStep(commands=tuple(commands))
    except ValidationError as exc:
        _, msg = _pydantic_reason(exc)
        raise GripFileError(msg, file=source, line=h.root_line, element=STEP_ROOT, field="commands") from None


def parse_manifest(data: bytes | str, source: str = "<string>") -> dict[str, str]:
    """Parse a ``grip.xml`` manifest into Grip fields (steps not included).

    :raises GripFileError: naming ``source``, line, element and field.
    """
    h = _sax(data, source, MANIFEST_ROOT)
    out: dict[str, str] = {}
    for key, value in h.root_attrs.items():
        if key not in _MANIFEST_ATTRS:
            raise GripFileError(f"unknown attribute (expected {', '.join(_MANIFEST_ATTRS)})", file=source,
                                line=h.root_line, element=MANIFEST_ROOT, field=key)
        target = _MANIFEST_ATTRS[key]
        if target is None:
            if value.strip() != "1":
                raise GripFileError(f"unsupported version {value[:20]!r}", file=source, line=h.root_line,
                                    element=MANIFEST_ROOT, field=key)
            continue
        out[target] = value
    out["_line"] = str(h.root_line)
    return out


def load_step(path: str | Path) -> GripStep:
    """Read a step file. :raises GripFileError: as :func:`parse_step`."""
    p = Path(path)
    return parse_step(_read_limited(p, str(p)), str(p))


def load_grip(directory: str | Path | Traversable, source: str | None = None) -> Grip:
    """Read a grip directory (``grip.xml`` plus its step files).

    :raises GripFileError: for a missing or invalid file, or steps that do not fit the category.
    """
    d: Path | Traversable = Path(directory) if isinstance(directory, str) else directory
    label = source if source is not None else str(directory)
    manifest_path = d / MANIFEST
    if not manifest_path.is_file():
        raise GripFileError(f"no {MANIFEST} manifest in the grip directory", file=label)
    mlabel = f"{label}/{MANIFEST}"
    fields: dict[str, Any] = parse_manifest(_read_limited(manifest_path, mlabel), mlabel)
    line = int(fields.pop("_line"))
    for step in STEP_NAMES:
        f = d / f"{step}.xml"
        if f.is_file():
            fields[step] = parse_step(_read_limited(f, f"{label}/{step}.xml"), f"{label}/{step}.xml")
    if "preshape" not in fields:
        raise GripFileError("the grip has no preshape.xml", file=label)
    try:
        return Grip(**fields)
    except ValidationError as exc:
        fld, msg = _pydantic_reason(exc)
        inv = {v: k for k, v in _MANIFEST_ATTRS.items() if v}
        raise GripFileError(msg, file=mlabel, line=line, element=MANIFEST_ROOT, field=inv.get(fld or "", fld)) from None


def write_step(step: GripStep, name: str | None = None) -> str:
    """The XML text of ``step`` (root form); :func:`parse_step` reads it back unchanged."""
    root_attrs = ' version="1"' + (f" name={quoteattr(name)}" if name else "")
    lines = ['<?xml version="1.0" encoding="utf-8"?>', f"<{STEP_ROOT}{root_attrs}>"]
    for c in step.commands:
        lines.append(f'  <Digit{c.digit} iState="{int(c.state)}" iVelocity="{c.velocity}" '
                     f'iStartTime="{c.start_ms}" iSendTime="{c.send_ms}"/>')
    lines.append(f"</{STEP_ROOT}>")
    return "\n".join(lines) + "\n"


def write_manifest(grip: Grip) -> str:
    """The ``grip.xml`` text of ``grip``."""
    attrs: Mapping[str, str] = {"version": "1", "name": grip.name, "title": grip.title, "category": grip.category.value,
                                "taxonomy": grip.taxonomy, "object": grip.object, "qr": grip.qr_payload}
    body = " ".join(f"{k}={quoteattr(v)}" for k, v in attrs.items())
    return f'<?xml version="1.0" encoding="utf-8"?>\n<{MANIFEST_ROOT} {body}/>\n'


def grip_files(grip: Grip) -> dict[str, str]:
    """File name -> XML text for every file of ``grip``'s directory (empty steps omitted)."""
    files = {MANIFEST: write_manifest(grip)}
    for step_name, step in grip.steps().items():
        if step.commands:
            files[f"{step_name}.xml"] = write_step(step, f"{grip.name} {step_name}")
    return files


def save_step(step: GripStep, path: str | Path, name: str | None = None) -> None:
    """Write a step file."""
    Path(path).write_text(write_step(step, name), encoding="utf-8")


def save_grip(grip: Grip, directory: str | Path) -> Path:
    """Write ``grip`` as a directory (created if needed); returns it."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    for fname, text in grip_files(grip).items():
        (d / fname).write_text(text, encoding="utf-8")
    return d
