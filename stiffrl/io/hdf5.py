"""Opening stiffrl's HDF5 files for reading, with the format and schema checks every reader needs."""

from __future__ import annotations

from pathlib import Path

import h5py


def open_checked(path: Path, fmt: str, version: int, what: str, error: type[ValueError]) -> h5py.File:
    """Open ``path`` read-only and check its ``format`` and ``schema_version`` attributes.

    Args:
        path: the file.
        fmt: the expected ``format`` attribute.
        version: the schema version this stiffrl reads.
        what: the kind of file in messages ("results file", "training log").
        error: the exception type to raise.

    Raises:
        error: a missing file, not HDF5, another format or another version; the message is one line
            naming the file.
    """
    if not path.is_file():
        raise error(f"{path}: no such file")
    try:
        f = h5py.File(path, "r")
    except OSError:
        raise error(f"{path}: not an HDF5 file (is it a stiffrl {what}?)") from None
    if f.attrs.get("format") != fmt:
        f.close()
        raise error(f"{path}: not a stiffrl {what} (no format attribute {fmt!r})")
    found = int(f.attrs.get("schema_version", -1))
    if found != version:
        f.close()
        raise error(f"{path}: {what} schema version {found}, this stiffrl reads version {version}")
    return f
