"""JSON document files: strict parsing (no NaN/inf), errors that name the file, atomic writes
(a document is either written whole or not at all)."""
from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any, Callable, Mapping, TypeVar

from nurbs_cnc.core.errors import InputError

T = TypeVar("T")


def process_umask() -> int:
    """The process umask, read without setting it (os.umask would change it for every thread)."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    return 0o022


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to a temporary file beside ``path``, fsync it, then rename it over ``path``.

    A failure (disk, permissions, a signal) leaves no partial file and any previous file intact.
    The file gets the usual ``0666 & ~umask`` mode, not mkstemp's 0600: documents are for sharing.
    """
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    if not directory.is_dir():
        raise InputError(f"cannot write {str(target)!r}: directory {str(directory)!r} does not exist")
    fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{target.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, 0o666 & ~process_umask())
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return target


def first_nonfinite(value, path: str) -> str | None:
    """Dotted path (``path.key[i]...``) of the first NaN / inf float inside a JSON-like value, or None."""
    if isinstance(value, float) and not math.isfinite(value):
        return path
    if isinstance(value, Mapping):
        for key, item in value.items():
            found = first_nonfinite(item, f"{path}.{key}")
            if found:
                return found
    elif isinstance(value, (list, tuple)):
        for i, item in enumerate(value):
            found = first_nonfinite(item, f"{path}[{i}]")
            if found:
                return found
    return None


def load_json(text: str | bytes, what: str) -> Any:
    """``json.loads`` that refuses NaN / Infinity (they are not JSON, and no document holds them)."""
    def reject(constant: str) -> Any:
        raise InputError(f"{what}: {constant} is not valid (NaN/inf are rejected)")

    try:
        return json.loads(text, parse_constant=reject)
    except json.JSONDecodeError as error:
        raise InputError(f"{what} is not valid JSON: {error}") from None


def read_document(path: str | os.PathLike, what: str, parse: Callable[[str], T]) -> T:
    """Read ``path`` and ``parse`` its text; every error names the file."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{what} file {str(path)!r} does not exist") from None
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(f"cannot read {what} file {str(path)!r}: {error}") from None
    try:
        return parse(text)
    except InputError as error:
        raise InputError(f"{path}: {error}") from None
