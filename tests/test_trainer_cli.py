"""train.py end to end on a tiny generated dataset: single run, resume, loss-ablation multirun."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

sys.path.insert(0, str(Path(__file__).parent))
from test_denoise_data import write_tiny_sequence  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("syn")
    write_tiny_sequence(root, "10", seed=0)
    write_tiny_sequence(root, "19", seed=1)
    return root


def run(args, tiny, tmp):
    common = ["experiment=smoke", f"data.root={tiny}", "data.train_sequences=[10]",
              "data.stride=2", f"data.cache_dir={tmp / 'cache'}",
              "model.widths=[8,16,32]", "model.lstm_hidden=16", "model.head=[16]"]  # fmt: skip
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    p = subprocess.run([sys.executable, str(REPO / "train.py"), *args, *common], cwd=tmp,
                       capture_output=True, text=True, timeout=300, env=env)  # fmt: skip
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-3000:]
    return p


@pytest.mark.slow
def test_train_and_resume(tiny, tmp_path):
    out = tmp_path / "run"
    run(["denoise", f"out_dir={out}", "trainer.epochs=1"], tiny, tmp_path)
    ck = torch.load(out / "last.ckpt", weights_only=True)
    assert ck["epoch"] == 1 and ck["model_name"] == "DenoiseNet"
    assert ck["config"]["loss"]["weights"]["geo"] > 0 and ck["config"]["task"] == "denoise"
    assert (out / ".hydra" / "config.yaml").is_file()
    run(["denoise", f"out_dir={out}", "resume=true"], tiny, tmp_path)  # 2 epochs (smoke)
    hist = [json.loads(x) for x in (out / "metrics.jsonl").read_text().splitlines()]
    assert [h["epoch"] for h in hist] == [1, 2]
    assert torch.load(out / "last.ckpt", weights_only=True)["epoch"] == 2
    # export the shipped-checkpoint format and run it through the Denoiser interface
    from dlc.denoise.dnet import DNetDenoiser, export_dnet

    export_dnet(out / "best.ckpt", tmp_path / "dnet.pt")
    small = torch.load(tmp_path / "dnet.pt", weights_only=True)
    assert not any(k.startswith("model.") for k in small["model"])
    res = DNetDenoiser(tmp_path / "dnet.pt")(torch.rand(50, 4).numpy())
    assert res.kept.shape == (50,)


@pytest.mark.slow
def test_loss_ablation_multirun(tiny, tmp_path):
    out = tmp_path / "sweep"
    run(["denoise", "-m", "loss=no_geo,no_outlier", f"out_dir={out}", "trainer.epochs=1"], tiny,
        tmp_path)  # fmt: skip
    runs = sorted(p.name for p in out.iterdir() if (p / "last.ckpt").is_file())
    assert len(runs) == 2 and any("no_geo" in r for r in runs)
    ck = torch.load(out / next(r for r in runs if "no_geo" in r) / "last.ckpt", weights_only=True)
    assert ck["config"]["loss"]["weights"]["geo"] == 0.0
    assert "train/geo" not in ck["metrics"] and "train/outlier" in ck["metrics"]
    # without the outlier term the logit means nothing: the export removes no point
    from dlc.denoise.dnet import DNetDenoiser, export_dnet

    no_out = out / next(r for r in runs if "no_outlier" in r) / "last.ckpt"
    assert export_dnet(no_out, tmp_path / "no_outlier.pt")["threshold"] == float("inf")
    assert DNetDenoiser(tmp_path / "no_outlier.pt")(torch.rand(50, 4).numpy()).kept.all()


def test_unknown_task_message():
    p = subprocess.run([sys.executable, str(REPO / "train.py"), "nope"], capture_output=True,
                       text=True, timeout=60)  # fmt: skip
    assert p.returncode != 0 and "unknown task 'nope'" in p.stderr and "denoise" in p.stderr
