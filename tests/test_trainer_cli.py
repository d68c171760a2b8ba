"""train.py end to end on a tiny generated dataset (single run, resume, loss-ablation multirun,
export), and what the training configs compose to."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate
from test_denoise_data import write_tiny_sequence

from dlc.config_path import config_dir
from dlc.train import TrainerConfig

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
    assert ck["config"]["loss"]["weights"]["geo"] > 0
    assert ck["config"]["task"]["_target_"] == "dlc.train.denoise_task.make_denoise_task"
    assert (out / ".hydra" / "config.yaml").is_file()
    run(["denoise", f"out_dir={out}", "resume=true"], tiny, tmp_path)  # 2 epochs (smoke)
    hist = [json.loads(x) for x in (out / "metrics.jsonl").read_text().splitlines()]
    assert [h["epoch"] for h in hist] == [1, 2]
    assert torch.load(out / "last.ckpt", weights_only=True)["epoch"] == 2
    # export the shipped-checkpoint format (the CLI) and run it through the Denoiser interface
    from dlc.denoise.dnet import DNetDenoiser

    p = subprocess.run([sys.executable, "-m", "dlc.train.export", str(out / "best.ckpt"),
                        str(tmp_path / "dnet.pt")], capture_output=True, text=True, timeout=120,
                       env={**os.environ, "OMP_NUM_THREADS": "1"}, cwd=tmp_path)  # fmt: skip
    assert p.returncode == 0, p.stderr[-3000:]
    small = torch.load(tmp_path / "dnet.pt", weights_only=True)
    assert not any(k.startswith("model.") for k in small["model"])
    cal = small["calibration"]
    assert cal["split"] == "val" and small["threshold"] == cal["threshold"]
    assert 0 <= cal["precision"] <= 1 and cal["f1"] > 0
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
    from dlc.denoise.dnet import DNetDenoiser
    from dlc.train.export import export_dnet

    no_out = out / next(r for r in runs if "no_outlier" in r) / "last.ckpt"
    assert export_dnet(no_out, tmp_path / "no_outlier.pt")["threshold"] == float("inf")
    assert DNetDenoiser(tmp_path / "no_outlier.pt")(torch.rand(50, 4).numpy()).kept.all()


@pytest.mark.slow
def test_distilled_training_and_teacher_calibration(tiny, tmp_path):
    """model=dnet_lite distilled from a teacher: the distillation term is logged and falls, and
    the export sets the threshold at which the student removes the teacher's share of the
    validation maps."""

    from dlc.checkpoint import save_checkpoint
    from dlc.data.denoise_dataset import LocalMapCache
    from dlc.denoise.dnet import DNetDenoiser
    from dlc.models import DenoiseNet
    from dlc.train.export import export_dnet

    torch.manual_seed(3)
    teacher = DenoiseNet(widths=[8, 16, 32], lstm_hidden=16, head=[16])
    with torch.no_grad():  # a decisive teacher (random ones score every point near 0)
        teacher.head[-1].weight[6].mul_(40.0)
    entries = {"model_name": "DenoiseNet", "model_config": teacher.config_dict(),
               "model": teacher.state_dict(), "threshold": 0.0}  # fmt: skip
    save_checkpoint(entries, tmp_path / "t.pt")
    out = tmp_path / "lite"
    run(["denoise", "model=dnet_lite", f"data.teacher={tmp_path / 't.pt'}",
         "loss.weights.distill=1.0", f"out_dir={out}", "trainer.epochs=3",
         "trainer.max_steps_per_epoch=6"], tiny, tmp_path)  # fmt: skip
    hist = [json.loads(x) for x in (out / "metrics.jsonl").read_text().splitlines()]
    assert hist[-1]["train/distill"] < hist[0]["train/distill"]
    saved = export_dnet(out / "last.ckpt", tmp_path / "lite.pt")
    cal = saved["calibration"]
    assert cal["rule"] == "teacher_removal" and saved["threshold"] == cal["threshold"]
    # recomputed by hand on the validation maps (sequence 19 of the tiny set)
    from dlc.data.denoise_dataset import synthetic_maps

    maps = synthetic_maps(tiny, ["19"], window=None, stride=2, voxel_m=0.2,
                          keyframe_distance_m=2.0)  # fmt: skip
    cache = LocalMapCache(tmp_path / "cache")
    t, s = DNetDenoiser(tmp_path / "t.pt"), DNetDenoiser(tmp_path / "lite.pt")
    pts = [cache.get(k, fn)[0].points for k, fn in maps]
    n = sum(len(p) for p in pts)
    share_t = sum(int((~t(p).kept).sum()) for p in pts) / n
    share_s = sum(int((~s(p).kept).sum()) for p in pts) / n
    assert cal["teacher_removed"] == pytest.approx(share_t)
    assert abs(share_s - share_t) <= 2.0 / n + 1e-9


def test_unknown_task_message():
    p = subprocess.run([sys.executable, str(REPO / "train.py"), "nope"], capture_output=True,
                       text=True, timeout=60)  # fmt: skip
    assert p.returncode != 0 and "unknown task 'nope'" in p.stderr and "denoise" in p.stderr


def test_config_dir_is_the_checkout_configs():
    assert config_dir() == REPO / "configs"
    assert (config_dir() / "train" / "denoise" / "train.yaml").is_file()


def composed(task: str, overrides: list[str]):
    root = config_dir()
    with initialize_config_dir(str(root / "train" / task), version_base="1.3"):
        return compose("train", [*overrides, f"hydra.searchpath=[file://{root}]"])


def schedule(cfg) -> tuple[float, list[float]]:
    """(lr, lr after each of 3 epochs) of the composed trainer's optimizer and scheduler."""
    tc = TrainerConfig.from_any(cfg.trainer)
    opt = tc.optimizer([torch.nn.Parameter(torch.zeros(1))])
    sched = tc.scheduler(opt)
    lrs = []
    for _ in range(3):
        opt.step()
        sched.step()
        lrs.append(opt.param_groups[0]["lr"])
    return tc.epochs, lrs


def test_training_configs_compose_to_the_documented_schedules():
    epochs, lrs = schedule(composed("denoise", []))  # experiment=cpu: 1e-3 x0.3 every 8 epochs
    assert epochs == 20 and lrs == pytest.approx([1e-3] * 3)
    epochs, lrs = schedule(composed("denoise", ["experiment=paper"]))
    assert epochs == 180 and lrs == pytest.approx([1e-4] * 3)
    _, lrs = schedule(composed("denoise", ["experiment=paper", "trainer.scheduler.step_size=2"]))
    assert lrs == pytest.approx([1e-4, 1e-5, 1e-5])
    # the shipped paper-size D-Net: data=transfer, 30 epochs, 1e-3 x0.3 / 12
    cfg = composed("denoise", ["experiment=transfer"])
    epochs, lrs = schedule(cfg)
    assert epochs == 30 and lrs == pytest.approx([1e-3] * 3) and cfg.model.k_small == 16
    assert cfg.data.sources[-1].root == "datasets/synthetic_weather"
    # the real-time D-Net: dnet_lite distilled from the shipped paper-size D-Net, 120 epochs,
    # 1e-3 x0.3 every 48
    cfg = composed("denoise", ["experiment=lite"])
    epochs, lrs = schedule(cfg)
    assert epochs == 120 and lrs == pytest.approx([1e-3] * 3)
    assert (cfg.trainer.scheduler.step_size, cfg.trainer.scheduler.gamma) == (48, 0.3)
    assert (cfg.model.k_small, cfg.model.widths, cfg.model.lstm_hidden) == (8, [16, 32, 64], 32)
    assert cfg.model.visibility_feature and not composed("denoise", []).model.visibility_feature
    assert cfg.data.teacher == "checkpoints/denoise_net.pt" and cfg.loss.weights.distill == 1.0
    assert [src.root for src in cfg.data.sources] == [
        "datasets/synthetic_loop", "datasets/synthetic_pipeline", "datasets/synthetic_sensors",
        "datasets/synthetic_weather"]  # fmt: skip
    assert (
        cfg.data.patch.intensity_augment.enabled
        and cfg.data.patch.intensity_augment.gain[0] == 0.05
    )
    # its fine-tune for single scans and dark reflections: the same student and data, from
    # the shipped weights, with single-scan maps and darkened ghosts
    cfg = composed("denoise", ["experiment=lite_scans"])
    epochs, lrs = schedule(cfg)
    assert epochs == 40 and lrs == pytest.approx([3e-4] * 3)
    assert cfg.init_from == "checkpoints/denoise_net_lite.pt" and cfg.data.single_scan_every == 2
    assert cfg.model.k_small == 8 and cfg.data.teacher == "checkpoints/denoise_net.pt"
    assert cfg.data.patch.intensity_augment.ghost_prob == 0.5
    assert composed("denoise", []).data.patch.intensity_augment.ghost_prob == 0.0
    epochs, lrs = schedule(composed("loopnet", []))  # 1e-3 x0.85 per epoch, 12 epochs
    assert epochs == 12 and lrs == pytest.approx([1e-3 * 0.85**k for k in (1, 2, 3)])
    cfg = composed("loopnet", ["experiment=paper"])  # the paper's schedule wins over the profile
    epochs, lrs = schedule(cfg)
    assert epochs == 280 and lrs == pytest.approx([5e-4 * 0.98**k for k in (1, 2, 3)])
    assert cfg.data.epoch_size == 8192 and cfg.trainer.batch_size == 32
    # the shipped LC-Net: five sensors, 60 epochs x0.96
    cfg = composed("loopnet", ["experiment=sensors"])
    epochs, lrs = schedule(cfg)
    assert epochs == 60 and lrs == pytest.approx([1e-3 * 0.96**k for k in (1, 2, 3)])
    assert cfg.data.root == "datasets/synthetic_loop"
    assert [src.root for src in cfg.data.extra_sources] == ["datasets/synthetic_sensors"]
    assert "50" in cfg.data.forbidden_sequences  # the sensor test sequences
    # the noisy-scene LC-Net: fine-tuned from it with weather and D-Net keyframes
    cfg = composed("loopnet", ["experiment=noise"])
    epochs, lrs = schedule(cfg)
    assert epochs == 20 and lrs == pytest.approx([3e-4 * 0.96**k for k in (1, 2, 3)])
    assert cfg.init_from == "checkpoints/lc_net.pt"
    assert cfg.data.denoiser._target_ == "dlc.denoise.dnet.DNetDenoiser"
    assert cfg.data.denoised_fraction == 0.5 and composed("loopnet", []).data.denoiser is None
    roots = [src.root for src in cfg.data.extra_sources]
    assert "datasets/synthetic_weather" in roots and "datasets/synthetic_sensors" in roots
    assert {"110", "117", "50"} <= set(cfg.data.forbidden_sequences)  # bench_noise's tests
    # another scheduler: the profile's gamma is the exponential one's, so drop it
    _, lrs = schedule(
        composed("loopnet", ["trainer/scheduler=constant", "~trainer.scheduler.gamma"])
    )
    assert lrs == pytest.approx([1e-3] * 3)


def test_training_configs_instantiate_their_nodes():
    from dlc.losses.denoise import DenoiseLoss
    from dlc.models.denoise_net import DenoiseNetConfig
    from dlc.models.lc_net import LCNetConfig
    from dlc.train.denoise_data import ParisMaps, SyntheticMaps
    from dlc.train.loopnet_task import LoopData

    cfg = composed("denoise", ["loss=no_geo", "trainer=ddp", "resume=true"])
    assert isinstance(instantiate(cfg.model, _convert_="all"), DenoiseNetConfig)
    loss = instantiate(cfg.loss, _convert_="all")
    assert isinstance(loss, DenoiseLoss) and loss.weights["geo"] == 0.0
    assert loss.weights["outlier"] == 1.0  # the other terms as in loss=full
    assert isinstance(instantiate(cfg.data, _convert_="all"), SyntheticMaps)
    tc = TrainerConfig.from_any(cfg.trainer)
    assert tc.resume is True and tc.num_workers == 2
    paris = instantiate(composed("denoise", ["data=paris"]).data, _convert_="all")
    assert isinstance(paris, ParisMaps) and paris.patch["n_query"] == 384
    cfg = composed("loopnet", ["model=point"])
    model = instantiate(cfg.model, _convert_="all")
    assert isinstance(model, LCNetConfig) and model.encoder == "point" and model.knn == 12
    assert isinstance(instantiate(cfg.data, _convert_="all"), LoopData)


@pytest.mark.slow
def test_loopnet_train_export_and_load(tiny, tmp_path):
    from dlc.loop.lcnet import load_lcnet

    out = tmp_path / "loop"
    args = [f"data.root={tiny}", "data.train_sequences=[10]", "data.val_sequences=[19]",
            f"data.cache_dir={tmp_path / 'cache'}", "data.min_distance=0.4",
            "data.search_radius=5", "data.revisit_gap_s=0", "data.epoch_size=16",
            "data.val_size=8", "data.gt_rows=16", "data.gt_cols=90", "trainer.batch_size=4",
            "trainer.epochs=3", "trainer.progress=false", "model.widths=[8,16]", "model.rows=8",
            "model.cols=60", "model.descriptor_dim=16", f"out_dir={out}"]  # fmt: skip
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    p = subprocess.run([sys.executable, str(REPO / "train.py"), "loopnet", *args], cwd=tmp_path,
                       capture_output=True, text=True, timeout=300, env=env)  # fmt: skip
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-3000:]
    hist = [json.loads(x) for x in (out / "metrics.jsonl").read_text().splitlines()]
    assert hist[-1]["train/loss"] < hist[0]["train/loss"]
    assert [h["lr"] for h in hist] == pytest.approx([1e-3 * 0.85**k for k in range(3)])
    p = subprocess.run([sys.executable, "-m", "dlc.train.export", str(out / "last.ckpt"),
                        str(tmp_path / "lc.pt")], capture_output=True, text=True, timeout=120,
                       env=env, cwd=tmp_path)  # fmt: skip
    assert p.returncode == 0, p.stderr[-3000:]
    x = torch.rand(2, 4, 8, 60)
    outs = []
    for path in (out / "last.ckpt", tmp_path / "lc.pt"):  # training and exported layouts
        model, proj, ckpt = load_lcnet(path)
        assert proj.rows == 8 and proj.cols == 60
        assert ckpt["model_config"]["context_m"] == 0.0  # the detector describes alike
        with torch.no_grad():
            outs.append(model(x, torch.roll(x, 6, -1))["overlap_logit"])
    assert torch.equal(outs[0], outs[1])


def test_pooled_sources_get_an_operating_point_each(tiny, tmp_path):
    """A run that pooled two sources exports its threshold chosen on all validation maps and
    one per source, each the max-F1 threshold of that source's own calibration patches; the
    denoiser takes one by name, and an unknown name is one ConfigError naming those it has."""
    from omegaconf import OmegaConf

    from dlc.checkpoint import save_checkpoint
    from dlc.denoise.dnet import DNetDenoiser
    from dlc.errors import ConfigError
    from dlc.models import DenoiseNet
    from dlc.train.export import (
        calibrate_threshold,
        calibration_patches,
        export_dnet,
        run_data,
    )

    other = tmp_path / "syn_other"
    write_tiny_sequence(other, "10", seed=5)
    write_tiny_sequence(other, "19", seed=6)
    cfg = composed(
        "denoise",
        [
            "data=transfer",
            "model.widths=[8,16,32]",
            "model.lstm_hidden=16",
            "model.head=[16]",
            f"data.cache_dir={tmp_path / 'cache'}",
        ],
    )
    cfg.data.sources = [{"root": str(r), "train_sequences": ["10"], "val_sequences": ["19"],
                         "stride": 2} for r in (tiny, other)]  # fmt: skip
    config = OmegaConf.to_container(cfg, resolve=True)
    torch.manual_seed(1)
    model = DenoiseNet(widths=[8, 16, 32], lstm_hidden=16, head=[16]).eval()
    save_checkpoint({"model_name": "DenoiseNet", "model_config": model.config_dict(),
                     "model": model.state_dict(), "config": config, "epoch": 1},
                    tmp_path / "run.ckpt")  # fmt: skip
    saved = export_dnet(tmp_path / "run.ckpt", tmp_path / "dnet.pt")
    points = saved["operating_points"]
    assert set(points) == {"all", tiny.name, other.name}
    assert points[tiny.name] != points[other.name]  # so the teacher check below can tell them apart
    assert saved["threshold"] == points["all"]
    by_source = run_data(config).maps_by_source("val")
    for name in (tiny.name, other.name):
        expected = calibrate_threshold(model, calibration_patches(config, by_source[name]))
        assert points[name] == pytest.approx(expected["threshold"])
    den = DNetDenoiser(tmp_path / "dnet.pt", operating_point=other.name)
    assert den.threshold == pytest.approx(points[other.name])
    with pytest.raises(ConfigError, match=f"operating_point=nowhere.*{tiny.name}"):
        DNetDenoiser(tmp_path / "dnet.pt", operating_point="nowhere")
    # distilled from that export: per source, the student removes its teacher's share of that
    # source's maps at the teacher's operating point of the same name
    from dlc.data.denoise_dataset import LocalMapCache
    from dlc.train.export import calibrate_operating_points

    student = DenoiseNet(widths=[8, 16, 32], lstm_hidden=16, head=[16]).eval()
    distilled = {**config, "data": {**config["data"], "teacher": str(tmp_path / "dnet.pt")}}
    cals = calibrate_operating_points(student, distilled)
    cache = LocalMapCache(tmp_path / "cache")
    for name in (tiny.name, other.name):
        teacher = DNetDenoiser(tmp_path / "dnet.pt", operating_point=name)
        pts = [cache.get(k, fn)[0].points for k, fn in by_source[name]]
        share = sum(int((~teacher(p).kept).sum()) for p in pts) / sum(len(p) for p in pts)
        assert cals[name]["rule"] == "teacher_removal"
        assert cals[name]["teacher_removed"] == pytest.approx(share)
        mine = DNetDenoiser(model=student, threshold=cals[name]["threshold"])
        removed = sum(int((~mine(p).kept).sum()) for p in pts) / sum(len(p) for p in pts)
        assert abs(removed - share) <= 2.0 / sum(len(p) for p in pts) + 1e-9
