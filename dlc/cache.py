"""The one cache key: a short, stable hash of the parameters that define a cached artefact."""

from __future__ import annotations

import hashlib
import json
from typing import Any


def cache_key(params: Any = None, **kwargs: Any) -> str:
    """12 hex digits of the SHA-1 of ``params`` (or of the keyword arguments) as sorted JSON;
    values JSON cannot encode are hashed by their ``str``."""
    obj = kwargs if params is None else params
    blob = json.dumps(obj, sort_keys=True, default=str).encode()
    return hashlib.sha1(blob).hexdigest()[:12]
