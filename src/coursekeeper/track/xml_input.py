"""The XML input of route files (RTZ, GPX): the encoding an XML declaration names, the text expat
is given (the bytes, or the text decoded by Python for an encoding expat does not read), and
the element tree with the line of each element for messages, parsed without loading a DTD or
external entities.
"""
from __future__ import annotations

import re
import xml.etree.ElementTree as ET

from ..errors import DataError

#: encodings expat reads itself; others declared in the XML declaration are decoded by Python
_EXPAT_ENCODINGS = ("utf-8", "utf8", "utf-16", "utf16", "iso-8859-1", "latin-1", "latin1",
                    "us-ascii", "ascii")


_DECLARATION = re.compile(rb'\s*<\?xml[^>]*?encoding\s*=\s*["\']([A-Za-z0-9._:-]+)["\']')


def _declared(data: bytes) -> str | None:
    """The encoding an XML declaration names (None without one)."""
    m = _DECLARATION.match(data)
    return m.group(1).decode() if m else None


def _xml_input(data: bytes, src: str) -> bytes | str:
    """What expat parses: the bytes (expat honours the declared encodings it knows and the
    byte-order marks), or for another declared encoding (windows-1252, ISO-8859-15, ...) the
    text decoded by Python (expat reads a str as what it is, whatever its declaration)."""
    import codecs
    if data[:3] == codecs.BOM_UTF8 or data[:2] in (codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE):
        return data
    m = _DECLARATION.match(data)
    if m is None or m.group(1).decode().lower() in _EXPAT_ENCODINGS:
        return data
    enc = m.group(1).decode()
    try:
        text = data.decode(enc)
    except LookupError:
        raise DataError(f"{src}:1: declared encoding {enc!r} is unknown") from None
    except UnicodeDecodeError as e:
        raise DataError(f"{src}: not {enc} text as declared (byte {e.start})") from None
    return text


def _parse_xml(data: bytes | str, src: str) -> tuple[ET.Element, dict[int, int]]:
    """The element tree of an XML file and the line of each element (for messages), built
    with expat in its declared encoding (no DTD or external entities are loaded)."""
    from xml.parsers import expat

    raw = _xml_input(data, src) if isinstance(data, bytes) else data
    p = expat.ParserCreate(namespace_separator="}")
    lines: dict[int, int] = {}
    stack: list[ET.Element] = []
    roots: list[ET.Element] = []

    def start(tag: str, attrs: dict) -> None:
        tag = "{" + tag if "}" in tag else tag
        # a namespaced attribute (xsi:type, ...) keeps its namespace: {ns}name, as in ET
        el = ET.Element(tag, {("{" + k if "}" in k else k): v for k, v in attrs.items()})
        lines[id(el)] = p.CurrentLineNumber
        (stack[-1].append(el) if stack else roots.append(el))
        stack.append(el)

    p.StartElementHandler = start
    p.EndElementHandler = lambda tag: stack.pop()
    try:
        p.Parse(raw, True)
    except expat.ExpatError as e:
        raise DataError(f"{src}:{e.lineno}: column {e.offset}: not well-formed XML "
                        f"({expat.ErrorString(e.code)})") from None
    return roots[0], lines
