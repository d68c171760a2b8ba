"""When a benchmark may reuse a finished run: same script, same overrides, same weights.

``make_tables`` and ``bench_noise`` skip a configuration whose folder already holds a finished
run (``run=missing``). Its command line alone does not say which weights ran: a checkpoint
replaced under the same path (a new ``checkpoints/lc_net.pt``) would leave its old results in
the tables. So each run records its inputs in ``inputs.json``: the script, its overrides and the
SHA-256 of every checkpoint file it may read (``checkpoints/**/*.pt`` of the repository and any
override value naming a ``.pt`` / ``.ckpt`` file). A run is reused only when they all match.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from pathlib import Path

#: the record a run's folder holds next to its results
RECORD = "inputs.json"
_WEIGHTS = (".pt", ".ckpt")


def file_digest(path: Path) -> str:
    """SHA-256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def run_inputs(script: str, args: Sequence[str], repo: Path, weights: bool = True) -> dict:
    """What a run of ``script`` with ``args`` (``key=value`` overrides) depends on beyond its
    data: the overrides and, with ``weights``, the digests of the checkpoint files it may read."""
    files: dict[str, str] = {}
    if weights:
        candidates = sorted((repo / "checkpoints").rglob("*"))
        for arg in args:
            value = arg.split("=", 1)[-1]
            if value.endswith(_WEIGHTS):
                candidates.append(Path(value) if Path(value).is_absolute() else repo / value)
        for path in candidates:
            if path.suffix in _WEIGHTS and path.is_file():
                files[str(path.resolve())] = file_digest(path)
    return {"script": script, "args": [str(a) for a in args], "weights": files}


def record_inputs(out: Path, inputs: dict) -> None:
    """Write ``inputs`` into run folder ``out`` (after the run finished)."""
    (out / RECORD).write_text(json.dumps(inputs, indent=1) + "\n")


def same_inputs(out: Path, inputs: dict) -> bool:
    """Whether run folder ``out`` recorded exactly ``inputs`` (False without a record)."""
    try:
        return json.loads((out / RECORD).read_text()) == inputs
    except (OSError, json.JSONDecodeError):
        return False
