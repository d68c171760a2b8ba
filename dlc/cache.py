"""The one cache key: a short, stable hash of the parameters that define a cached artefact."""

from __future__ import annotations

import hashlib
import json
import os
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
