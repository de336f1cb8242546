"""What every contract shares: reading a JSON document of a given schema, its file reference
(path + sha256), and the toolkit stamp written into every document."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import EggFileError, EggValueError
from .audit import Audit

#: written into every document as ``"toolkit"``
TOOLKIT = f"egg {__version__}"


def rounded(x, digits: int = 9) -> list:
    """``x`` as (nested) JSON lists of floats rounded to ``digits`` decimals: 1e-9, a nanometre
    for the metre documents, far below any fabrication tolerance."""
    return np.round(np.asarray(x, dtype=float), digits).tolist()


@dataclass(frozen=True)
class FileRef:
    """Which file a document was made from: its path as given and the sha256 of its bytes."""

    path: str
    sha256: str

    def to_dict(self) -> dict:
        return {"path": self.path, "sha256": self.sha256}

    @classmethod
    def of(cls, path: str | Path) -> "FileRef":
        """The reference of an existing file."""
        try:
            data = Path(path).read_bytes()
        except OSError as exc:
            raise EggFileError(f"{path}: cannot read ({exc.strerror}); check the path") from None
        return cls(str(path), hashlib.sha256(data).hexdigest())

    @classmethod
    def from_dict(cls, value, name: str, audit: Audit) -> "FileRef":
        value = audit.mapping(value, name)
        return cls(str(value.get("path", "")), str(value.get("sha256", "")))


def load(path: str | Path, schema: str, fix: str) -> tuple[dict, FileRef]:
    """Read the JSON document at ``path`` and check that its ``schema`` is ``schema``.

    Returns the raw dict and the file's :class:`FileRef`. A missing file, bad JSON or another
    schema is a one-line :class:`EggFileError`/:class:`EggValueError` naming ``fix``.
    """
    path = Path(path)
    if not path.is_file():
        raise EggFileError(f"{path}: no such file; {fix}")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise EggFileError(f"{path}: cannot read ({exc.strerror}); check its permissions") from None
    try:
        doc = json.loads(data)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise EggFileError(f"{path}: not valid JSON ({exc}); {fix}") from None
    check_schema(doc, schema, str(path), fix)
    return doc, FileRef(str(path), hashlib.sha256(data).hexdigest())


def check_schema(doc, schema: str, where: str, fix: str) -> None:
    """Refuse a document that is not a JSON object of ``schema`` (same name and version)."""
    found = doc.get("schema") if isinstance(doc, dict) else None
    if found == schema:
        return
    kind = "a JSON object" if isinstance(doc, dict) else f"a JSON {type(doc).__name__}"
    name, _, version = schema.partition("/")
    if isinstance(found, str) and found.partition("/")[0] == name:
        raise EggValueError(f"{where}: schema {found!r}, this toolkit reads {schema!r}; {fix} with this version")
    raise EggValueError(f"{where}: not an {schema} document ({kind} with schema {found!r}); {fix}")
