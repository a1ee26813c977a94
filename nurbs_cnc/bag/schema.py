"""Message definitions for MCAP schemas (encoding ``ros2msg``), in rosbag2's layout.

rosbag2's MCAP plugin stores, per message type, the type's own ``.msg`` file followed by each
type it depends on, transitively and once only: a newline, a line of 80 ``=``, a line
``MSG: pkg/Type`` and that type's ``.msg`` text. Dependencies are visited depth first, each
level in sorted order, and named as they are written in the field declarations
(``std_msgs/Header``, not ``std_msgs/msg/Header``). Readers (Foxglove, rosbags, mcap_ros2) split
on that delimiter to decode CDR without the message packages installed.

The ``.msg`` files are looked up in ``<prefix>/share/<pkg>/msg/`` for each prefix of
``AMENT_PREFIX_PATH`` and then this Python environment's prefix (where the PyPI ROS wheels put
them).
"""
from __future__ import annotations

import json
import os
import re
import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Sequence

from nurbs_cnc.core.errors import InputError

DELIMITER = "=" * 80 + "\n"
ENCODING = "ros2msg"
# A field declaration's type at the start of a line: "pkg/Type[] name", "Type[3] name", "float64 x".
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_TYPE_NAME = re.compile(r"^([a-zA-Z][a-zA-Z0-9_]*)/(?:(msg)/)?([a-zA-Z][a-zA-Z0-9_]*)$")
PRIMITIVES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
})
_MAX_DEPTH = 50


@dataclass(frozen=True)
class MessageDefinition:
    """A schema: ``name`` 'pkg/msg/Type', ``text`` the full definition, ``dependencies`` the
    'pkg/Type' names appended after the root text, in file order."""

    name: str
    text: str
    dependencies: tuple[str, ...]
    encoding: str = ENCODING

    @property
    def data(self) -> bytes:
        return self.text.encode("utf-8")


def split_type_name(type_name: str) -> tuple[str, str]:
    """'pkg/msg/Type' or 'pkg/Type' -> ('pkg', 'Type'); anything else is an InputError."""
    match = _TYPE_NAME.match(type_name or "")
    if not match:
        raise InputError(f"message type {type_name!r} is not of the form 'pkg/msg/Type'")
    return match.group(1), match.group(3)


def canonical_type_name(type_name: str) -> str:
    package, name = split_type_name(type_name)
    return f"{package}/msg/{name}"


def search_prefixes() -> tuple[Path, ...]:
    prefixes = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(Path(sys.prefix))
    return tuple(dict.fromkeys(prefixes))


class MessageDefinitionCache:
    """Finds and assembles ``.msg`` definitions; caches each file it reads.

    ``prefixes`` overrides the install prefixes searched (see the module docstring).
    """

    def __init__(self, prefixes: Sequence[Path | str] | None = None):
        self._prefixes = tuple(Path(p) for p in prefixes) if prefixes is not None else None
        self._texts: dict[tuple[str, str], str] = {}

    @property
    def prefixes(self) -> tuple[Path, ...]:
        return self._prefixes if self._prefixes is not None else search_prefixes()

    def msg_path(self, type_name: str) -> Path:
        package, name = split_type_name(type_name)
        for prefix in self.prefixes:
            path = prefix / "share" / package / "msg" / f"{name}.msg"
            if path.is_file():
                return path
        raise InputError(
            f"no definition of {type_name!r}: {package}/msg/{name}.msg is not under share/ of "
            f"any prefix ({', '.join(str(p) for p in self.prefixes)}); is the package installed "
            "and AMENT_PREFIX_PATH set?")

    def msg_text(self, type_name: str) -> str:
        key = split_type_name(type_name)
        if key not in self._texts:
            self._texts[key] = self.msg_path(type_name).read_text(encoding="utf-8")
        return self._texts[key]

    def definition(self, type_name: str) -> MessageDefinition:
        """The full schema of ``type_name`` in rosbag2's layout."""
        root = canonical_type_name(type_name)
        seen: set[tuple[str, str]] = set()
        order: list[str] = []

        def append(name: str, depth: int) -> str:
            if depth > _MAX_DEPTH:
                raise InputError(f"definition of {root} nests deeper than {_MAX_DEPTH} levels")
            text = self.msg_text(name)
            package = split_type_name(name)[0]
            parts = [text]
            for dependency in sorted(dependencies(text, package)):
                key = split_type_name(dependency)
                if key in seen:
                    continue
                seen.add(key)
                order.append(dependency)
                parts.append("\n" + DELIMITER + f"MSG: {dependency}\n" + append(dependency, depth + 1))
            return "".join(parts)

        return MessageDefinition(root, append(root, 0), tuple(order))

    def type_hash(self, type_name: str) -> str:
        """The RIHS01 type description hash rosidl generated for ``type_name`` ('' if absent)."""
        package, name = split_type_name(type_name)
        json_path = self.msg_path(type_name).with_suffix(".json")
        try:
            document = json.loads(json_path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return ""
        wanted = f"{package}/msg/{name}"
        for entry in document.get("type_hashes", []):
            if entry.get("type_name") == wanted:
                return str(entry.get("hash_string", ""))
        return ""


def dependencies(text: str, package: str) -> set[str]:
    """The non-primitive field types declared in ``.msg`` text, as 'pkg/Type'.

    Comment lines and constants of primitive type are not field types; a bare type name
    refers to ``package``.
    """
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in PRIMITIVES:
            continue
        found.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return found


@lru_cache(maxsize=None)
def _default_cache() -> MessageDefinitionCache:
    return MessageDefinitionCache()


def message_definition(type_name: str) -> MessageDefinition:
    """The rosbag2-layout schema of ``type_name`` from the installed ``.msg`` files."""
    return _default_cache().definition(type_name)


def type_description_hash(type_name: str) -> str:
    return _default_cache().type_hash(type_name)
