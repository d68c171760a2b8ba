"""A training's ``out_dir``: where a run starts (``resume``, ``overwrite``) and its
``metrics.jsonl``, kept consistent with the checkpoint it goes on from.

- ``resume=true``: continue ``out_dir/last.ckpt``; an error when there is none.
- ``resume=auto``: continue ``last.ckpt`` when it exists, else start (a requeued job).
- ``resume=false``: start; ``out_dir`` must hold no earlier training unless ``overwrite=true``,
  which removes that training's files first.

On every start ``metrics.jsonl`` is cut back to the epoch the run goes on from (0 for a fresh
start), so that an epoch recorded after the last checkpoint is not listed twice.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

from dlc.checkpoint import load_checkpoint
from dlc.errors import ConfigError, DataError

#: what a training writes into its out_dir (Hydra's ``.hydra/`` is not one of them)
TRAINING_OUTPUTS = ("last.ckpt", "best.ckpt", "metrics.jsonl", "summary.json", "tb")
#: outputs that only a finished epoch writes: they mean an earlier training, even without a
#: ``last.ckpt`` (``tb/`` and ``metrics.jsonl`` are left by a run stopped in its first epoch)
FINISHED_OUTPUTS = ("best.ckpt", "summary.json")


def check_resume_setting(resume: object, overwrite: bool) -> None:
    """Raise :class:`ConfigError` for a ``resume`` that is not true|false|auto, or one that
    contradicts ``overwrite=true``."""
    if not (isinstance(resume, bool) or resume == "auto"):
        raise ConfigError(f"resume={resume!r}: not one of true|false|auto")
    if overwrite and resume is not False:
        raise ConfigError(
            f"overwrite=true with resume={str(resume).lower()}: overwrite starts afresh, "
            "resume continues; set one of them"
        )


def _present(out_dir: Path, names: tuple[str, ...]) -> list[str]:
    return [n for n in names if (out_dir / n).exists()]


def prepare_out_dir(
    out_dir: str | Path, resume: bool | str, overwrite: bool, is_main: bool = True
) -> Path | None:
    """The checkpoint a training in ``out_dir`` goes on from, or None for a fresh start (see
    the module docstring). Raises :class:`ConfigError` naming ``out_dir`` and the fix, or the
    :class:`DataError` of a damaged ``last.ckpt`` (checked here, before any data are built);
    with ``overwrite`` (rank 0 only, ``is_main``) the earlier training's files are removed."""
    check_resume_setting(resume, overwrite)
    out_dir = Path(out_dir)
    last = out_dir / "last.ckpt"
    if last.is_file() and resume is not False:
        load_checkpoint(last)
        return last
    if resume is True:
        have = _present(out_dir, ("best.ckpt",))
        also = f" (it holds {have[0]}: copy it to last.ckpt to resume from it)" if have else ""
        raise ConfigError(
            f"resume=true: {out_dir} holds no last.ckpt to resume from{also}; use resume=auto "
            "(resume when last.ckpt exists, else start) or a fresh out_dir"
        )
    earlier = _present(out_dir, TRAINING_OUTPUTS if resume is False else FINISHED_OUTPUTS)
    if earlier and not overwrite:
        how = "resume=true continues it, " if last.is_file() else ""
        how += "overwrite=true" if resume is False else "resume=false overwrite=true"
        raise ConfigError(
            f"out_dir={out_dir} holds an earlier training ({', '.join(earlier)}): {how} "
            "replaces it, or use a fresh out_dir"
        )
    if overwrite and is_main:
        for name in _present(out_dir, TRAINING_OUTPUTS):
            path = out_dir / name
            if path.is_dir():
                shutil.rmtree(path)
            else:
                path.unlink()
        for tmp in out_dir.glob(".*.ckpt.*.tmp"):  # a save cut short
            tmp.unlink()
    return None


def cut_history(path: str | Path, epoch: int, rewrite: bool = True) -> list[dict]:
    """The records of ``metrics.jsonl`` up to ``epoch``; with ``rewrite`` the file is cut back
    to them (atomically) when it holds later ones. A line cut short at the end of the file (a
    write stopped by a kill or a full disk) is dropped; any other unreadable line is a
    :class:`DataError` naming the file and the line."""
    path = Path(path)
    if not path.is_file():
        return []
    text = path.read_text()
    lines = text.splitlines()
    records, cut_short = [], False
    for i, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            if i == len(lines) and not text.endswith("\n"):
                print(f"{path}: dropped line {i}, cut short: {line[:40]!r}")
                cut_short = True
                continue
            raise DataError(path, f"line {i} is not a JSON record: {line[:60]!r}") from None
        if not isinstance(records[-1], dict) or "epoch" not in records[-1]:
            raise DataError(path, f"line {i} has no 'epoch': {line[:60]!r}")
    kept = [r for r in records if r["epoch"] <= epoch]
    if rewrite and (len(kept) < len(records) or cut_short):
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        tmp.write_text("".join(json.dumps(r) + "\n" for r in kept))
        os.replace(tmp, path)
        if len(kept) < len(records):
            print(f"{path}: cut back to epoch {epoch} ({len(records) - len(kept)} later record(s))")
    return kept
