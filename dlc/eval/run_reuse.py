"""When a benchmark may reuse a finished run: same script, overrides, weights, code and data.

``make_tables`` and ``bench_noise`` skip a configuration whose folder already holds a finished
run (``run=missing``). Its command line alone does not say what ran: a checkpoint replaced under
the same path (a new ``checkpoints/lc_net.pt``), a changed default in ``configs/`` or in the
code, or a sequence generated again under the same name would leave old results in the tables.
So each run records its inputs in ``inputs.json``: the script, its overrides, the SHA-256 of
every checkpoint file it may read (``checkpoints/**/*.pt`` of the repository and any override
value naming a ``.pt`` / ``.ckpt`` file), one SHA-256 of the repository's ``configs/**/*.yaml``
and ``dlc/**/*.py`` and one of its data files' names, sizes and modification times. A run is
reused only when they all match.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Sequence
from functools import lru_cache
from pathlib import Path

from dlc.cache import data_digest, file_digest

#: the record a run's folder holds next to its results
RECORD = "inputs.json"
_WEIGHTS = (".pt", ".ckpt")
#: the repository files whose content decides what a run does besides its overrides
CODE_GLOBS = ("configs/**/*.yaml", "dlc/**/*.py")


@lru_cache(maxsize=8)
def code_digest(repo: Path) -> str:
    """SHA-256 (hex) of the names and bytes of ``repo``'s :data:`CODE_GLOBS` files (once per
    process: a benchmark's runs all use the code it started with)."""
    h = hashlib.sha256()
    for path in sorted({p for pattern in CODE_GLOBS for p in repo.glob(pattern)}):
        if path.is_file():
            h.update(str(path.relative_to(repo)).encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def kitti_data(root: str | Path, sequence: str) -> list[Path]:
    """The files a run on KITTI-layout ``sequence`` under ``root`` reads: its folder and its
    pose file (``sequences/NN/``, ``poses/NN.txt``)."""
    root = Path(root)
    return [root / "sequences" / sequence, root / "poses" / f"{sequence}.txt"]


def run_inputs(
    script: str,
    args: Sequence[str],
    repo: Path,
    weights: bool = True,
    data: Iterable[Path] = (),
) -> dict:
    """What a run of ``script`` with ``args`` (``key=value`` overrides) depends on: the
    overrides, with ``weights`` the digests of the checkpoint files it may read, the digest of
    the repository's configs and code (:func:`code_digest`) and of the ``data`` files it reads
    (:func:`data_digest`: sequence folders, pose files)."""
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
    return {"script": script, "args": [str(a) for a in args], "weights": files,
            "code": code_digest(Path(repo).resolve()), "data": data_digest(data)}  # fmt: skip


def record_inputs(out: Path, inputs: dict) -> None:
    """Write ``inputs`` into run folder ``out`` (after the run finished)."""
    (out / RECORD).write_text(json.dumps(inputs, indent=1) + "\n")


def same_inputs(out: Path, inputs: dict) -> bool:
    """Whether run folder ``out`` recorded exactly ``inputs`` (False without a record)."""
    try:
        return json.loads((out / RECORD).read_text()) == inputs
    except (OSError, json.JSONDecodeError):
        return False
