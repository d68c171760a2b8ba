import json
import os
import subprocess
import sys
import textwrap
from functools import partial
from pathlib import Path

import pytest
import torch
from torch import nn
from torch.optim.lr_scheduler import ConstantLR, ExponentialLR, StepLR
from torch.utils.data import Dataset

from dlc.checkpoint import load_checkpoint, load_model_weights
from dlc.errors import ConfigError, DataError
from dlc.train import Task, Trainer


class Noisy(Dataset):
    """y = 2x + 1 with per-epoch augmentation noise drawn from a (seed, epoch, i) generator."""

    def __init__(self, n=24):
        g = torch.Generator().manual_seed(0)
        self.x = torch.randn(n, 3, generator=g)
        self.epoch = 0

    def set_epoch(self, epoch):
        self.epoch = epoch

    def __len__(self):
        return len(self.x)

    def __getitem__(self, i):
        g = torch.Generator().manual_seed(1000 * self.epoch + i)
        x = self.x[i] + 0.01 * torch.randn(3, generator=g)
        return x, 2 * x.sum(0, keepdim=True) + 1


class Toy(Task):
    monitor = "mse"
    model_name = "toy"

    def __init__(self, width=8):
        super().__init__()
        self.width = width
        self.net = nn.Sequential(
            nn.Linear(3, width), nn.Dropout(0.1), nn.ReLU(), nn.Linear(width, 1)
        )

    def model_config(self):
        return {"width": self.width}

    def training_step(self, batch):
        x, y = batch
        mse = ((self.net(x) - y) ** 2).mean()
        reg = 1e-4 * sum((p**2).sum() for p in self.parameters())
        return {"loss": mse + reg, "mse": mse, "reg": reg}

    def validation_step(self, batch):
        x, y = batch
        return {"mse": float(((self.net(x) - y) ** 2).mean())}

    def log_images(self, writer, step):
        writer.add_image("toy", torch.zeros(3, 4, 4), step)


def cfg(**kw):
    base = dict(
        epochs=4,
        batch_size=5,
        optimizer=partial(torch.optim.Adam, lr=1e-2),
        scheduler=partial(StepLR, step_size=1, gamma=0.5),
        grad_clip=1.0,
        progress=False,
        seed=7,
    )
    base.update(kw)
    return base


def train(out, **kw):
    torch.manual_seed(123)  # model init
    task = Toy()
    summary = Trainer(cfg(**kw), task, Noisy(), Noisy(10), out_dir=out).fit()
    return task, summary


def test_resume_is_bit_identical(tmp_path):
    full, _ = train(tmp_path / "a")
    train(tmp_path / "b", epochs=2)
    resumed, summary = train(tmp_path / "b", epochs=4, resume=True)
    assert summary["epochs"] == 4
    for (k, a), (_, b) in zip(full.state_dict().items(), resumed.state_dict().items(), strict=True):
        assert torch.equal(a, b), k
    hist = [json.loads(x) for x in (tmp_path / "b" / "metrics.jsonl").read_text().splitlines()]
    assert [h["epoch"] for h in hist] == [1, 2, 3, 4]
    assert hist[-1]["lr"] == pytest.approx(1e-2 * 0.5**3)
    assert hist[-1]["val/mse"] < hist[0]["val/mse"]


def test_checkpoints_weights_only_and_contents(tmp_path):
    _, summary = train(tmp_path, epochs=2, scheduler=partial(ExponentialLR, gamma=0.9))
    for name in ("last.ckpt", "best.ckpt"):
        ck = torch.load(tmp_path / name, weights_only=True)
        assert {"model", "optimizer", "scheduler", "epoch", "rng", "config", "sha256"} <= set(ck)
    ck = load_checkpoint(tmp_path / "last.ckpt")
    assert ck["epoch"] == 2 and ck["model_config"] == {"width": 8}
    assert ck["best_epoch"] == load_checkpoint(tmp_path / "best.ckpt")["epoch"]
    assert ck["scheduler"]["_last_lr"] == pytest.approx([1e-2 * 0.9**2])  # stepped per epoch
    assert summary["best"] == pytest.approx(
        min(json.loads(x)["val/mse"] for x in (tmp_path / "metrics.jsonl").read_text().splitlines())
    )
    assert list((tmp_path / "tb").iterdir())  # TensorBoard events
    assert not list(tmp_path.glob(".*.tmp"))  # atomic writes leave no temp files


def test_bf16_and_mismatch_errors(tmp_path):
    _, s = train(tmp_path, epochs=1, precision="bf16", scheduler=partial(ConstantLR, factor=1.0,
                 total_iters=0))  # fmt: skip
    assert s["epochs"] == 1
    with pytest.raises(DataError, match="model 'toy', not 'other'"):
        load_model_weights(Toy(), tmp_path / "last.ckpt", model_name="other")
    with pytest.raises(DataError, match="width: checkpoint=8 vs config=16"):
        load_model_weights(Toy(16), tmp_path / "last.ckpt", model_config={"width": 16})
    with pytest.raises(DataError, match="shape mismatch"):
        load_model_weights(Toy(16), tmp_path / "last.ckpt")
    bad = tmp_path / "junk.ckpt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(DataError, match="junk.ckpt"):
        load_checkpoint(bad)
    with pytest.raises(ConfigError, match="unknown trainer setting"):
        Trainer({"epochz": 1}, Toy(), Noisy())
    with pytest.raises(ConfigError, match="precision"):
        Trainer({"precision": "fp16"}, Toy(), Noisy())


DDP_SCRIPT = textwrap.dedent(
    """
    import torch
    from test_trainer import Toy, Noisy, cfg
    from dlc.train import Trainer
    torch.manual_seed(123)
    task = Toy()
    Trainer(cfg(epochs=2, max_steps_per_epoch=2), task, Noisy(), Noisy(10), out_dir={out!r}).fit()
    flat = torch.cat([p.detach().flatten() for p in task.parameters()])
    torch.save(flat, {out!r} + f"/rank{{__import__('os').environ['RANK']}}.pt")
    """
)


@pytest.mark.slow
def test_ddp_two_cpu_processes(tmp_path):
    script = tmp_path / "ddp_run.py"
    script.write_text(DDP_SCRIPT.format(out=str(tmp_path)))
    path = os.pathsep.join(filter(None, [str(Path(__file__).parent), os.environ.get("PYTHONPATH")]))
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": path}  # the script imports Toy
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "torch.distributed.run",
            "--nproc_per_node=2",
            "--master_port=29517",
            str(script),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    a, b = torch.load(tmp_path / "rank0.pt"), torch.load(tmp_path / "rank1.pt")
    assert torch.equal(a, b)  # gradients were averaged: replicas stay identical
    assert (tmp_path / "last.ckpt").is_file()
    assert len((tmp_path / "metrics.jsonl").read_text().splitlines()) == 2  # rank 0 only
