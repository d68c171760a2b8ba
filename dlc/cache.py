"""The one cache key: a short, stable hash of the parameters that define a cached artefact;
the digests of files (their bytes) and of data folders (names, sizes, modification times)."""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any


def cache_key(params: Any = None, **kwargs: Any) -> str:
    """12 hex digits of the SHA-1 of ``params`` (or of the keyword arguments) as sorted JSON;
    values JSON cannot encode are hashed by their ``str``."""
    obj = kwargs if params is None else params
    blob = json.dumps(obj, sort_keys=True, default=str).encode()
    return hashlib.sha1(blob).hexdigest()[:12]


def save_npz_atomic(path: str | Path, **arrays: Any) -> None:
    """Write ``arrays`` to the ``.npz`` at ``path`` through a temporary file of this process,
    renamed into place: a reader never sees half a file, and processes filling one cache at
    once (two evaluations of the same sequence) never write into each other's file."""
    import numpy as np

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.npz")
    np.savez(tmp, **arrays)
    tmp.replace(path)


def file_digest(path: Path) -> str:
    """SHA-256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def data_digest(paths: Iterable[Path]) -> str:
    """SHA-256 (hex) of the name, size and modification time (ns) of every file at or under
    ``paths`` (a missing path counts as missing): a sequence written again differs."""
    h = hashlib.sha256()
    for root in paths:
        root = Path(root)
        files = sorted(root.rglob("*")) if root.is_dir() else [root]
        h.update(f"{root.resolve()}\0".encode())
        for path in files:
            if path.is_file():
                st = path.stat()
                h.update(
                    f"{path.relative_to(root.parent)}:{st.st_size}:{st.st_mtime_ns}\0".encode()
                )
            elif not path.exists():
                h.update(b"missing\0")
    return h.hexdigest()
