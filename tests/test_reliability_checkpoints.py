"""Checkpoints you can trust: each reproduction on a tiny model, asserting the
exception (or train.py's exit status), the one-line message and what is left on disk."""

import json
import os
import struct
import subprocess
import sys
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf
from test_trainer import Noisy, Toy, cfg

from dlc.checkpoint import HASH_KEY, content_hash, load_checkpoint, save_checkpoint
from dlc.config_path import config_dir
from dlc.denoise.dnet import DNetDenoiser
from dlc.errors import ConfigError, DataError
from dlc.loop.lcnet import LCNetDetector
from dlc.models import DenoiseNet
from dlc.models.lc_net import LCNet, LCNetConfig
from dlc.train import Trainer

REPO = Path(__file__).resolve().parents[1]
SMALL_DNET = dict(widths=[8, 16, 32], lstm_hidden=16, head=[16])
PROJECTION = {"rows": 16, "cols": 90, "fov_up_deg": 2.0, "fov_down_deg": -24.8}


@pytest.fixture(autouse=True)
def _one_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def cloud(n=400, seed=0):
    rng = np.random.default_rng(seed)
    xyz = np.c_[rng.uniform(-10, 10, (n, 2)), rng.uniform(-1.7, 2.0, (n, 1))]
    return np.c_[xyz, rng.uniform(0, 1, n)].astype(np.float32)


def dnet_checkpoint(path: Path, **entries) -> dict:
    torch.manual_seed(0)
    net = DenoiseNet(SMALL_DNET)
    ck = {"model_name": "DenoiseNet", "model_config": net.config_dict(),
          "model": net.state_dict(), "threshold": 0.0, **entries}  # fmt: skip
    return save_checkpoint(ck, path)


def storage_entry(path: Path, nth: int = 0) -> zipfile.ZipInfo:
    """The zip entry of the ``nth`` tensor storage of more than 64 bytes."""
    with zipfile.ZipFile(path) as z:
        entries = [i for i in z.infolist() if "/data/" in i.filename and i.file_size > 64]
    return sorted(entries, key=lambda i: i.filename)[nth]


def tensor_name(path: Path, nth: int = 0) -> str:
    return storage_entry(path, nth).filename


def tensor_span(path: Path, nth: int = 0) -> tuple[int, int]:
    """(offset, size) in the file of the raw bytes of the zip entry of the ``nth`` storage."""
    info = storage_entry(path, nth)
    raw = path.read_bytes()
    n, m = struct.unpack("<HH", raw[info.header_offset + 26 : info.header_offset + 30])
    return info.header_offset + 30 + n + m, info.file_size


def flip_file_bytes(path: Path, fraction: float = 0.01, nth: int = 0) -> None:
    """Invert ``fraction`` of one tensor's bytes in the file itself (its zip entry)."""
    start, size = tensor_span(path, nth)
    raw = bytearray(path.read_bytes())
    for i in range(start, start + max(1, int(size * fraction))):
        raw[i] ^= 0xFF
    path.write_bytes(bytes(raw))


def flip_and_resave(path: Path) -> None:
    """Invert 1 % of one tensor's bytes and write the file again with plain ``torch.save`` (a
    valid archive: only the content hash can tell)."""
    ck = torch.load(path, weights_only=True)
    key = max(ck["model"], key=lambda k: ck["model"][k].numel())
    flat = ck["model"][key].reshape(-1).view(torch.uint8)
    flat[: max(1, flat.numel() // 100)] ^= 0xFF
    torch.save(ck, path)


def nan_weights(path: Path) -> None:
    """Weights set to NaN and saved with a valid hash (a diverged training, exported)."""
    ck = torch.load(path, weights_only=True)
    for v in ck["model"].values():
        if v.is_floating_point():
            v.fill_(float("nan"))
    save_checkpoint({k: v for k, v in ck.items() if k != HASH_KEY}, path)


def nan_legacy(path: Path) -> None:
    """One NaN weight in a checkpoint of the earlier format (no hash)."""
    ck = torch.load(path, weights_only=True)
    next(v for v in ck["model"].values() if v.is_floating_point()).view(-1)[3] = float("nan")
    torch.save({**{k: v for k, v in ck.items() if k != HASH_KEY}, "format": "dlc-ckpt-1"}, path)


class Evil:
    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return os.system, (f"touch {self.marker}",)


def forbidden_global(path: Path) -> None:
    torch.save({"model": {}, "payload": Evil(path.with_name("pwned"))}, path)


def truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def strip_hash(path: Path) -> None:
    ck = torch.load(path, weights_only=True)
    torch.save({k: v for k, v in ck.items() if k != HASH_KEY}, path)


DAMAGE = {
    "1% of one tensor's bytes flipped in the file": (
        flip_file_bytes,
        "do not match their checksum",
    ),
    "1% flipped and re-saved by torch.save": (flip_and_resave, "does not match the SHA-256 hash"),
    "NaN weights (hashed)": (nan_weights, "unusable weights: .* are NaN or infinite"),
    "a NaN weight, legacy file without hash": (nan_legacy, "unusable weights: 1 of"),
    "random bytes": (lambda p: p.write_bytes(os.urandom(4096)), "not a dlc checkpoint"),
    "pickle with a forbidden global": (forbidden_global, "not a dlc checkpoint: .*system"),
    "truncated zip": (truncate, "damaged checkpoint: the zip archive is truncated"),
    "hash removed from a hashed format": (strip_hash, "format 'dlc-ckpt-2' but no sha256"),
    "empty file": (lambda p: p.write_bytes(b""), "empty file, not a dlc checkpoint"),
}


def assert_one_line(exc: pytest.ExceptionInfo, path: Path, pattern: str) -> str:
    msg = str(exc.value)
    assert msg.startswith(f"{path}: ") and "\n" not in msg, msg
    assert "weights_only" not in msg and "trusted" not in msg, msg
    assert exc.match(pattern)
    return msg


@pytest.mark.parametrize("case", DAMAGE, ids=list(DAMAGE))
def test_damaged_dnet_checkpoint_stops_at_construction(case, tmp_path):
    damage, pattern = DAMAGE[case]
    path = tmp_path / "dnet.pt"
    dnet_checkpoint(path)
    DNetDenoiser(path)  # intact: builds
    damage(path)
    before = path.read_bytes()
    with pytest.raises(DataError) as exc:
        DNetDenoiser(path)
    msg = assert_one_line(exc, path, pattern)
    assert "restore the file or export it again" in msg  # the fix; nothing is loaded instead
    assert path.read_bytes() == before  # left as it was, nothing written beside it
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dnet.pt"]


@pytest.mark.parametrize("damage", [flip_file_bytes, flip_and_resave])
def test_damage_that_torch_itself_loads(damage, tmp_path):
    """The first two cases load silently with torch alone: only the checks catch them."""
    path = tmp_path / "dnet.pt"
    good = dnet_checkpoint(path)["model"]
    damage(path)
    bad = torch.load(path, weights_only=True)["model"]
    assert any(not torch.equal(good[k], bad[k]) for k in good)


def test_bad_checkpoint_in_config_fails_when_the_component_is_built(tmp_path):
    from hydra.utils import instantiate

    bad = tmp_path / "bad.pt"
    bad.write_bytes(os.urandom(512))
    nodes = {"denoiser/dnet.yaml": {}, "loop/lcnet.yaml": {"sensor": PROJECTION}}
    for node, call in nodes.items():
        conf = OmegaConf.load(config_dir() / node)
        conf.checkpoint = str(bad)
        with pytest.raises(Exception) as exc:  # noqa: B017 - Hydra wraps the target's error
            built = instantiate(conf)
            if call:  # a _partial_ node: the SLAM stage calls it with sensor= at the start
                built(**call)
        cause = exc.value if isinstance(exc.value, DataError) else exc.value.__cause__
        assert isinstance(cause, DataError) and str(cause).startswith(f"{bad}: not a dlc"), node
    torch.manual_seed(0)
    net_cfg = LCNetConfig(rows=16, cols=90, widths=[8, 16], descriptor_dim=16)
    lc = tmp_path / "lc.pt"
    ck = {"model_name": "lc_net", "model": LCNet(net_cfg).state_dict(),
          "model_config": {**net_cfg.to_dict(), "projection": PROJECTION}}  # fmt: skip
    save_checkpoint(ck, lc)
    LCNetDetector(checkpoint=lc, sensor=PROJECTION)  # intact: builds
    nan_weights(lc)
    with pytest.raises(DataError) as exc:
        LCNetDetector(checkpoint=lc, sensor=PROJECTION)
    assert_one_line(exc, lc, "unusable weights")


def test_nan_threshold_is_refused(tmp_path):
    path = tmp_path / "dnet.pt"
    dnet_checkpoint(path, threshold=float("nan"))  # intact file, hash over the NaN
    with pytest.raises(DataError) as exc:
        DNetDenoiser(path)
    assert_one_line(exc, path, "stored threshold is NaN: set denoiser.threshold")
    dnet_checkpoint(path)
    with pytest.raises(ConfigError, match="denoiser.threshold=nan"):
        DNetDenoiser(path, threshold=float("nan"))


def test_export_of_a_damaged_checkpoint_is_one_error_line(two_epochs, tmp_path):
    src = copy_run(two_epochs, tmp_path / "run") / "best.ckpt"
    flip_file_bytes(src)
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "dlc.train.export", str(src), str(tmp_path / "out.pt")]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env, cwd=tmp_path)
    assert p.returncode == 2 and not (tmp_path / "out.pt").exists(), p.stderr[-2000:]
    assert p.stderr.strip() == (
        f"error: {src}: damaged checkpoint: the bytes of {tensor_name(src)} do not match their "
        f"checksum (changed after writing); {src.with_name('last.ckpt')} (epoch 2) is intact: "
        "use it instead"
    )


def test_shipped_checkpoints_carry_a_verified_hash():
    files = sorted((REPO / "checkpoints").glob("*.pt")) + sorted(
        (REPO / "checkpoints" / "ablations").glob("*.pt")
    )
    assert len(files) == 9  # D-Net real-time + paper size, LC-Net wide + narrow FOV, 5 ablations
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a legacy (hashless) file would warn
        for path in files:
            ck = load_checkpoint(path)
            assert ck["format"] == "dlc-ckpt-2" and ck[HASH_KEY] == content_hash(ck), path
            assert path.stat().st_size < 1.1e6, path


def test_content_hash_covers_every_entry_and_survives_a_round_trip(tmp_path):
    saved = dnet_checkpoint(tmp_path / "a.pt", epoch=3, metrics={"f1": 0.5})
    loaded = torch.load(tmp_path / "a.pt", weights_only=True)
    assert loaded[HASH_KEY] == saved[HASH_KEY] == content_hash(loaded)
    for change in ({"threshold": 0.25}, {"epoch": 4}, {"metrics": {"f1": 0.5000001}}):
        assert content_hash({**loaded, **change}) != loaded[HASH_KEY], change
    assert content_hash(dict(reversed(list(loaded.items())))) == loaded[HASH_KEY]


# -- training checkpoints and resume


def train(out, **kw):
    torch.manual_seed(123)
    task = Toy()
    summary = Trainer(cfg(**kw), task, Noisy(), Noisy(10), out_dir=out).fit()
    return task, summary


def epochs(out: Path) -> list[int]:
    return [json.loads(x)["epoch"] for x in (out / "metrics.jsonl").read_text().splitlines()]


def snapshot(out: Path) -> dict[str, bytes]:
    """The training's files (not Hydra's ``.hydra/`` and ``train.log``)."""
    return {p.name: p.read_bytes() for p in sorted(out.iterdir()) if p.is_file()
            and p.name != "train.log"}  # fmt: skip


@pytest.fixture(scope="module")
def two_epochs(tmp_path_factory):
    """A training stopped after epoch 2 of 4 (last.ckpt, best.ckpt, metrics.jsonl, tb/)."""
    out = tmp_path_factory.mktemp("run")
    train(out, epochs=2)
    return out


def copy_run(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst)
    return dst


RESUME_DAMAGE = {
    "last.ckpt bit-flipped in the file": (
        "last.ckpt", flip_file_bytes, "checksum", r"best\.ckpt \(epoch \d\) is intact: copy it"),
    "last.ckpt changed and re-saved": (
        "last.ckpt", flip_and_resave, "SHA-256", r"best\.ckpt \(epoch \d\) is intact"),
    "last.ckpt damaged, best.ckpt too": (
        "last.ckpt", flip_file_bytes, "checksum", "best.ckpt next to it is damaged too"),
    "last.ckpt damaged, no best.ckpt": (
        "last.ckpt", truncate, "truncated", "no best.ckpt next to it: train again"),
}  # fmt: skip


@pytest.mark.parametrize("case", RESUME_DAMAGE, ids=list(RESUME_DAMAGE))
@pytest.mark.parametrize("resume", [True, "auto"])
def test_damaged_last_ckpt_does_not_resume(case, resume, two_epochs, tmp_path):
    name, damage, problem, hint = RESUME_DAMAGE[case]
    out = copy_run(two_epochs, tmp_path / "run")
    damage(out / name)
    if "too" in case:
        flip_file_bytes(out / "best.ckpt")
    if "no best" in case:
        (out / "best.ckpt").unlink()
    before = snapshot(out)
    with pytest.raises(DataError) as exc:
        train(out, resume=resume)
    msg = assert_one_line(exc, out / name, problem)
    assert exc.match(hint), msg
    assert snapshot(out) == before  # nothing trained, nothing rewritten, no fallback


def test_resume_true_without_last_ckpt_is_an_error(tmp_path):
    out = tmp_path / "run"
    with pytest.raises(ConfigError, match=rf"resume=true: {out} holds no last.ckpt.*resume=auto"):
        train(out, resume=True)
    assert not out.exists()  # nothing created
    out.mkdir()
    torch.save({"marker": 1}, out / "best.ckpt")
    before = snapshot(out)
    with pytest.raises(ConfigError, match="it holds best.ckpt: copy it to last.ckpt"):
        train(out, resume=True)
    assert snapshot(out) == before and not (out / "tb").exists()  # best.ckpt not overwritten


def test_resume_auto_starts_fresh_or_continues(two_epochs, tmp_path):
    full, _ = train(tmp_path / "full", epochs=3)
    fresh, summary = train(tmp_path / "auto", epochs=3, resume="auto")  # no last.ckpt: start
    assert summary["epochs"] == 3 and epochs(tmp_path / "auto") == [1, 2, 3]
    out = copy_run(two_epochs, tmp_path / "cont")
    cont, _ = train(out, epochs=3, resume="auto")  # last.ckpt at epoch 2: continue
    assert epochs(out) == [1, 2, 3]
    for a, b, c in zip(full.parameters(), fresh.parameters(), cont.parameters(), strict=True):
        assert torch.equal(a, b) and torch.equal(a, c)


def test_fresh_start_refuses_an_earlier_training_unless_overwrite(two_epochs, tmp_path):
    out = copy_run(two_epochs, tmp_path / "run")
    before = snapshot(out)
    want = rf"out_dir={out} holds an earlier training \(last.ckpt.*resume=true continues it, "
    with pytest.raises(ConfigError, match=want + "overwrite=true replaces it"):
        train(out, epochs=2)
    assert snapshot(out) == before
    _, summary = train(out, epochs=1, overwrite=True)
    assert summary["epochs"] == 1 and epochs(out) == [1]  # not [1, 2, 1]
    assert load_checkpoint(out / "best.ckpt")["epoch"] == 1
    refused = {"resume='maybe': not one of true|false|auto": {"resume": "maybe"},
               "overwrite=true with resume=true": {"resume": True, "overwrite": True}}  # fmt: skip
    for want, bad in refused.items():
        with pytest.raises(ConfigError, match=want):
            Trainer(cfg(**bad), Toy(), Noisy())


class Stop(Exception):
    """A kill between two writes of an epoch."""


def stop_on(monkeypatch, what: str, epoch: int) -> None:
    """Make the trainer's write of ``what`` (last.ckpt / best.ckpt) at ``epoch`` raise."""
    import dlc.train.trainer as trainer

    real = {"last.ckpt": trainer.save_checkpoint, "best.ckpt": trainer.atomic_save}[what]

    def write(ck, path):
        if Path(path).name == what and ck["epoch"] == epoch:
            raise Stop
        return real(ck, path)

    name = "save_checkpoint" if what == "last.ckpt" else "atomic_save"
    monkeypatch.setattr(trainer, name, write)


def test_resume_cuts_metrics_back_to_the_checkpoint_epoch(monkeypatch, tmp_path):
    full, _ = train(tmp_path / "full", epochs=4)
    out = tmp_path / "run"
    with monkeypatch.context() as m:
        stop_on(m, "last.ckpt", epoch=3)  # metrics.jsonl has epoch 3, last.ckpt is epoch 2
        with pytest.raises(Stop):
            train(out, epochs=4)
    assert epochs(out) == [1, 2, 3] and load_checkpoint(out / "last.ckpt")["epoch"] == 2
    resumed, _ = train(out, epochs=4, resume=True)
    assert epochs(out) == [1, 2, 3, 4]  # not [1, 2, 3, 3, 4]
    for a, b in zip(full.parameters(), resumed.parameters(), strict=True):
        assert torch.equal(a, b)
    want = [json.loads(x)["val/mse"] for x in (tmp_path / "full" / "metrics.jsonl").open()]
    assert [json.loads(x)["val/mse"] for x in (out / "metrics.jsonl").open()] == want


def test_resume_auto_after_a_stop_in_the_first_epoch(monkeypatch, tmp_path):
    """A requeued job (resume=auto) stopped before its first last.ckpt starts again; a run that
    lost its last.ckpt but has finished epochs is not silently restarted."""
    full, _ = train(tmp_path / "full", epochs=2)
    out = tmp_path / "run"
    with monkeypatch.context() as m:
        stop_on(m, "last.ckpt", epoch=1)
        with pytest.raises(Stop):
            train(out, epochs=2, resume="auto")
    assert epochs(out) == [1] and not (out / "last.ckpt").exists() and (out / "tb").is_dir()
    again, _ = train(out, epochs=2, resume="auto")
    assert epochs(out) == [1, 2]  # not [1, 1, 2]
    for a, b in zip(full.parameters(), again.parameters(), strict=True):
        assert torch.equal(a, b)
    (out / "last.ckpt").unlink()
    before = snapshot(out)
    want = r"holds an earlier training \(best.ckpt, summary.json\): resume=false overwrite=true"
    with pytest.raises(ConfigError, match=want):
        train(out, epochs=3, resume="auto")
    assert snapshot(out) == before


def test_a_stop_before_best_ckpt_is_repaired_on_resume(monkeypatch, tmp_path):
    train(tmp_path / "full", epochs=3)
    best = load_checkpoint(tmp_path / "full" / "best.ckpt")
    out = tmp_path / "run"
    with monkeypatch.context() as m:
        stop_on(m, "best.ckpt", epoch=best["epoch"])
        with pytest.raises(Stop):
            train(out, epochs=3)
    train(out, epochs=3, resume=True)
    again = load_checkpoint(out / "best.ckpt")
    assert again["epoch"] == best["epoch"]
    for k, v in best["model"].items():
        assert torch.equal(v, again["model"][k]), k


def test_a_partial_last_metrics_line_is_dropped(two_epochs, tmp_path):
    out = copy_run(two_epochs, tmp_path / "run")
    with open(out / "metrics.jsonl", "a") as f:
        f.write('{"epoch": 3, "lr"')  # a write cut short
    train(out, epochs=3, resume=True)
    assert epochs(out) == [1, 2, 3]
    out = copy_run(two_epochs, tmp_path / "bad")
    (out / "metrics.jsonl").write_text("garbage\n" + (out / "metrics.jsonl").read_text())
    with pytest.raises(DataError, match=r"metrics.jsonl: line 1 is not a JSON record"):
        train(out, epochs=3, resume=True)


# -- through train.py: one 'error:' line, exit status 2, before any data are read


def train_py(out: Path, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, str(REPO / "train.py"), "denoise", f"out_dir={out}",
           f"data.root={out.parent / 'no_data'}", *args]  # fmt: skip
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env,
                          cwd=out.parent)  # fmt: skip


def test_train_py_reports_resume_errors_in_one_line(two_epochs, tmp_path):
    out = copy_run(two_epochs, tmp_path / "run")
    flip_file_bytes(out / "last.ckpt")
    before = snapshot(out)
    p = train_py(out, "resume=true")
    assert p.returncode == 2, p.stderr[-2000:]
    line = p.stderr.strip()
    assert "\n" not in line and line.startswith(f"error: {out / 'last.ckpt'}: damaged"), line
    assert "best.ckpt (epoch 2) is intact" in line and "Traceback" not in p.stderr
    assert snapshot(out) == before
    fresh = tmp_path / "fresh"
    p = train_py(fresh, "resume=true")
    assert p.returncode == 2, p.stderr[-2000:]
    assert p.stderr.strip() == (
        f"error: resume=true: {fresh} holds no last.ckpt to resume from; use resume=auto "
        "(resume when last.ckpt exists, else start) or a fresh out_dir"
    )
    assert sorted(p.name for p in fresh.iterdir()) == [".hydra", "train.log"]  # no tb/, no ckpt
