"""Hardened XML reading shared by the readers (URDF, MJCF, SDF).

:func:`parse` turns text into an ``xml.etree.ElementTree`` tree with the
standard library's expat parser, and:

- refuses any ``<!DOCTYPE ...>`` (so no entity can be declared: no entity
  expansion, no external entities -- a robot file never needs them);
- records the line of every element (:func:`line`), so error messages can
  name it;
- accepts an XML declaration that follows a blank line or a comment (real
  URDFs do this; expat refuses it with "XML or text declaration not at start
  of entity"): the declaration is dropped, the text keeps its lines.

:func:`floats` and :func:`number` read attributes into finite float64 values
with messages that name the file, element and line; the caller passes its
own error type.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
import xml.parsers.expat

import numpy as np

__all__ = ["XMLRefused", "floats", "line", "number", "parse", "where"]

# Line numbers ride along as an attribute no XML attribute can collide with
# (a namespaced key with an invalid namespace URI).
_LINE = "{finite-screw:}line"
_FILE = "{finite-screw:}file"

#: The largest magnitude a length or coordinate may have. Screw products
#: multiply and add a few such values; 1e150 keeps every product finite.
MAX_ABS = 1e150

_DECL = re.compile(rb"<\?xml[^>]*\?>")
_LEAD = re.compile(rb"\A(?:\s|<!--.*?-->)*", re.S)
_ENCODING = re.compile(rb"""encoding\s*=\s*["']([A-Za-z0-9._-]+)["']""")


class XMLRefused(ValueError):
    """Raised inside :func:`parse` for XML a robot file must not contain."""


def _late_declaration(data: bytes) -> tuple[bytes, bool]:
    """Drop an XML declaration that is preceded by blanks or comments."""
    lead = _LEAD.match(data).end()
    if lead == 0:
        return data, False
    match = _DECL.match(data, lead)
    if match is None:
        return data, False
    decl = match.group(0)
    enc = _ENCODING.search(decl)
    body = data[: match.start()] + b"\n" * decl.count(b"\n") + data[match.end():]
    if enc is not None and enc.group(1).lower().replace(b"_", b"-") not in (b"utf-8", b"utf8", b"us-ascii", b"ascii"):
        try:
            body = body.decode(enc.group(1).decode()).encode("utf-8")
        except (LookupError, UnicodeDecodeError):
            raise XMLRefused(f"cannot decode the text as {enc.group(1).decode()!r}") from None
    return body, True


def parse(text: str | bytes, label: str) -> tuple[ET.Element, bool]:
    """``(root element, moved)``: ``moved`` is True when a late XML
    declaration was dropped (the caller may warn). Raises :class:`XMLRefused`
    or ``ET.ParseError``-like ``ValueError`` with a message that names the line."""
    data = text.encode("utf-8") if isinstance(text, str) else bytes(text)
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    data, moved = _late_declaration(data)

    builder = ET.TreeBuilder()
    parser = xml.parsers.expat.ParserCreate()

    def start(tag, attrs):
        attrs[_LINE] = parser.CurrentLineNumber
        attrs[_FILE] = label
        builder.start(tag, attrs)

    def refuse_doctype(name, *_):
        raise XMLRefused(f"line {parser.CurrentLineNumber}: a <!DOCTYPE {name}> is not allowed "
                         f"(no entities: a robot file needs none)")

    def refuse_entity(*_):
        raise XMLRefused(f"line {parser.CurrentLineNumber}: entity declarations are not allowed")

    parser.StartElementHandler = start
    parser.EndElementHandler = builder.end
    parser.CharacterDataHandler = builder.data
    parser.StartDoctypeDeclHandler = refuse_doctype
    parser.EntityDeclHandler = refuse_entity
    parser.ExternalEntityRefHandler = lambda *_: refuse_entity()
    parser.SetParamEntityParsing(xml.parsers.expat.XML_PARAM_ENTITY_PARSING_NEVER)
    try:
        parser.Parse(data, True)
    except xml.parsers.expat.ExpatError as e:
        raise XMLRefused(f"malformed XML: {xml.parsers.expat.ErrorString(e.code)}: line {e.lineno}, "
                         f"column {e.offset}") from None
    return builder.close(), moved


def line(element: ET.Element) -> int | None:
    """The line an element starts on (None for elements built in code)."""
    return element.attrib.get(_LINE)


def file_of(element: ET.Element, default: str) -> str:
    return element.attrib.get(_FILE, default)


def where(element: ET.Element, label: str | None = None) -> str:
    """``file:line: <tag name="...">`` for messages."""
    name = element.get("name")
    tag = f"<{element.tag}{f' name={name!r}' if name else ''}>"
    n = line(element)
    return f"{file_of(element, label or '<string>')}{f':{n}' if n else ''}: {tag}"


def attributes(element: ET.Element) -> dict:
    """The element's own attributes (without the line bookkeeping)."""
    return {k: v for k, v in element.attrib.items() if k not in (_LINE, _FILE)}


def copy_tree(element: ET.Element) -> ET.Element:
    """A deep copy that keeps the line bookkeeping."""
    new = ET.Element(element.tag, dict(element.attrib))
    new.text, new.tail = element.text, element.tail
    new.extend(copy_tree(c) for c in element)
    return new


def floats(text: str, n: int | tuple, what: str, error, limit: float = MAX_ABS) -> np.ndarray:
    """Finite numbers from a space-separated attribute; ``n`` a count or a
    tuple of allowed counts; each of magnitude at most ``limit``."""
    parts = text.replace(",", " ").split()
    try:
        values = np.array([float(p) for p in parts], dtype=np.float64)
    except ValueError:
        raise error(f"{what}: {text!r} is not a list of numbers") from None
    counts = (n,) if isinstance(n, int) else n
    if len(values) not in counts:
        raise error(f"{what}: expected {' or '.join(map(str, counts))} numbers, got {len(values)} in {text!r}")
    if not np.all(np.isfinite(values)):
        raise error(f"{what}: non-finite number in {text!r}")
    if np.any(np.abs(values) > limit):
        raise error(f"{what}: {text!r} has a value above {limit:g} in magnitude (it would overflow "
                    f"the screw products)")
    return values


def number(text: str, what: str, error, *, allow_inf: bool = False, limit: float = MAX_ABS) -> float:
    """One number; NaN refused; infinities only with ``allow_inf``."""
    try:
        value = float(text)
    except ValueError:
        raise error(f"{what}: {text!r} is not a number") from None
    if math.isnan(value) or (math.isinf(value) and not allow_inf):
        raise error(f"{what}: {text!r} is not a finite number")
    if math.isfinite(value) and abs(value) > limit:
        raise error(f"{what}: {text!r} is above {limit:g} in magnitude (it would overflow the screw products)")
    return value


_LEADING_NUMBER = re.compile(r"\s*[-+]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|inf(?:inity)?|nan)", re.I)


def lenient_number(text: str, what: str, error) -> tuple[float, str]:
    """``(value, rest)``: the number that starts ``text`` and what follows it.

    libsdformat reads ``2.35"`` as 2.35 (a stream read stops at the first
    character that is not part of the number); readers use this for values
    kinematics does not use, and warn when ``rest`` is not empty. Text that
    does not start with a number, or starts with NaN, raises ``error``.
    """
    match = _LEADING_NUMBER.match(text)
    if match is None:
        raise error(f"{what}: {text!r} is not a number")
    value = float(match.group(0))
    if math.isnan(value):
        raise error(f"{what}: {text!r} is not a finite number")
    return value, text[match.end():].strip()
