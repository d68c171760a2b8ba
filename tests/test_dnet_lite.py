"""The real-time D-Net: distillation targets and loss, device / precision choice,
the lite variant against its reference, and bench_denoise end to end on tiny data."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from test_denoise_data import write_tiny_sequence

from dlc.checkpoint import save_checkpoint
from dlc.data.denoise_dataset import DenoisePatches, PatchConfig, synthetic_maps
from dlc.data.teacher import TeacherLogits
from dlc.device import resolve_device, resolve_precision
from dlc.errors import ConfigError
from dlc.losses.denoise import DenoiseLoss, distill_loss
from dlc.models.denoise_net import DenoiseNet, DenoiseNetConfig

REPO = Path(__file__).resolve().parents[1]
LITE = DenoiseNetConfig(k_small=8, k_large=8, widths=[16, 32, 64], lstm_hidden=32, head=[32])
SHIPPED = {"full": REPO / "checkpoints" / "denoise_net.pt",
           "lite": REPO / "checkpoints" / "denoise_net_lite.pt"}  # fmt: skip


@pytest.fixture(scope="module")
def tiny_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("lite")
    write_tiny_sequence(root, "00", frames=6, seed=3)
    return root


def save_dnet(path: Path, cfg: DenoiseNetConfig | None = None, seed: int = 0) -> Path:
    torch.manual_seed(seed)
    m = DenoiseNet(cfg or DenoiseNetConfig(widths=[8, 16, 32], lstm_hidden=16, head=[16]))
    save_checkpoint({"model_name": "DenoiseNet", "model_config": m.config_dict(),
                     "model": m.state_dict()}, path)  # fmt: skip
    return path


def test_distill_loss_by_hand():
    t = torch.tensor([-3.0, 0.0, 2.0])
    assert float(distill_loss(t.clone(), t)) == pytest.approx(0.0, abs=1e-6)
    # student at 0 (p = 1/2) against a certain teacher: BCE = ln 2, target entropy ~ 0
    big = torch.tensor([30.0, -30.0])
    assert float(distill_loss(torch.zeros(2), big)) == pytest.approx(np.log(2), abs=1e-6)
    # T^2 scaling: T = 2 on logits 0 vs 30 -> 4 * (ln 2 - H(sigmoid(15)))
    assert float(distill_loss(torch.zeros(1), torch.tensor([30.0]), 2.0)) == pytest.approx(
        4 * np.log(2), abs=1e-4
    )
    s = torch.zeros(1, requires_grad=True)
    distill_loss(s, torch.tensor([2.0])).backward()
    assert float(s.grad) < 0  # pushed toward the teacher's positive logit


def test_distill_weight_needs_the_teacher():
    loss = DenoiseLoss({"geo": 0.0, "rep": 0.0, "normal": 0.0, "outlier": 0.0, "distill": 1.0})
    out = {"logit": torch.zeros(1, 4), "points": torch.zeros(1, 4, 3),
           "normal": torch.zeros(1, 4, 3)}  # fmt: skip
    batch = {"noise": torch.zeros(1, 4)}
    with pytest.raises(ConfigError, match="data.teacher"):
        loss(out, batch)
    terms = loss(out, {**batch, "teacher_logit": torch.zeros(1, 4)})
    assert set(terms) == {"loss", "distill"} and float(terms["loss"]) == pytest.approx(0.0)


def test_teacher_logits_cached_and_in_patches(tiny_root, tmp_path):
    ckpt = save_dnet(tmp_path / "teacher.pt")
    maps = synthetic_maps(tiny_root, ["00"], window=3, stride=2)
    cache = tmp_path / "cache"
    teacher = TeacherLogits(ckpt, cache)
    pcfg = PatchConfig(n_query=64, n_context=192, n_gt=96)
    ds = DenoisePatches(maps, LITE, pcfg, patches_per_map=1, cache_dir=cache, teacher=teacher)
    ds.prepare(progress=False)
    key, _ = maps[0]
    lm = ds.cache.get(key, maps[0][1])[0]
    from dlc.denoise.dnet import DNetDenoiser

    direct = DNetDenoiser(ckpt, chunk=4096).model.predict(lm.points, chunk=4096, seed=0)["logit"]
    np.testing.assert_allclose(teacher.logits(key, lm.points), direct, atol=1e-5)
    assert (teacher.folder / f"{key}.npy").is_file()
    # a second instance reads the file and never builds the teacher network
    again = TeacherLogits(ckpt, cache)
    np.testing.assert_array_equal(again.logits(key, lm.points), teacher.logits(key, lm.points))
    assert again._model is None
    s = ds[0]
    tl = s["teacher_logit"].numpy()
    assert tl.shape == (2, 64) and np.array_equal(tl[0], tl[1])  # same points in both views
    assert np.isin(tl[0], teacher.logits(maps[0][0], ds.cache.get(*maps[0])[0].points)).all()
    with pytest.raises(ConfigError, match="data.teacher"):
        TeacherLogits(tmp_path / "missing.pt", cache)


def test_distillation_lowers_the_loss(tiny_root, tmp_path):
    """A few steps of the student against the teacher's targets lower the distillation term."""
    ckpt = save_dnet(tmp_path / "teacher.pt", seed=1)
    maps = synthetic_maps(tiny_root, ["00"], window=3, stride=2)
    pcfg = PatchConfig(n_query=64, n_context=192, n_gt=96)
    ds = DenoisePatches(maps, LITE, pcfg, 1, tmp_path / "cache",
                        teacher=TeacherLogits(ckpt, tmp_path / "cache"))  # fmt: skip
    from dlc.train.denoise_task import DenoiseTask

    torch.manual_seed(0)
    only_distill = {"geo": 0.0, "rep": 0.0, "normal": 0.0, "outlier": 0.0, "distill": 1.0}
    task = DenoiseTask(DenoiseNet(LITE), DenoiseLoss(only_distill))
    batch = {k: v[None] for k, v in ds[0].items()}
    # a decisive teacher: the random one's logits are near 0, which a new student matches already
    batch["teacher_logit"] = 4.0 * torch.sign(
        batch["teacher_logit"] - batch["teacher_logit"].median()
    )
    opt = torch.optim.Adam(task.parameters(), lr=3e-3)
    first = None
    for _ in range(40):
        terms = task.training_step(batch)
        first = float(terms["distill"].detach()) if first is None else first
        opt.zero_grad()
        terms["loss"].backward()
        opt.step()
    assert float(task.training_step(batch)["distill"]) < 0.5 * first


def test_device_and_precision(monkeypatch):
    import dlc.device as device

    cpu = torch.device("cpu")
    assert resolve_device("cpu") == cpu
    assert resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    if not torch.cuda.is_available():
        with pytest.raises(ConfigError, match="no GPU"):
            resolve_device("cuda")
    with pytest.raises(ConfigError, match="device="):
        resolve_device("tpu")
    monkeypatch.setattr(device, "cpu_flags", lambda: frozenset({"avx2", "amx_bf16"}))
    assert resolve_precision("auto", cpu) == torch.bfloat16
    monkeypatch.setattr(device, "cpu_flags", lambda: frozenset({"avx2", "fma"}))
    assert resolve_precision("auto", cpu) == torch.float32
    assert resolve_precision("bf16", cpu) == torch.bfloat16
    with pytest.raises(ConfigError, match="precision="):
        resolve_precision("fp16", cpu)


def _tiny_map(root: Path) -> np.ndarray:
    from dlc.eval.denoise_maps import labelled_local_map
    from dlc.io import KittiSequence

    pts, _, _ = labelled_local_map(KittiSequence(root, "00"), 5, 3, 1.0)
    return pts


@pytest.mark.skipif(not all(p.is_file() for p in SHIPPED.values()), reason="no shipped D-Nets")
def test_shipped_lite_agrees_with_the_full_model(tiny_root):
    """The shipped real-time D-Net loads, costs a fraction of the full one and takes the same
    removal decision on most points of a tiny map; bf16 agrees with its own fp32."""
    from dlc.denoise.dnet import DNetDenoiser

    pts = _tiny_map(tiny_root)
    full = DNetDenoiser(SHIPPED["full"], precision="fp32")
    lite = DNetDenoiser(SHIPPED["lite"], precision="fp32", chunk=4096)
    assert lite.model.flops_per_point() < 0.1 * full.model.flops_per_point()
    k_full, k_lite = full(pts).kept, lite(pts).kept
    assert np.mean(k_full == k_lite) > 0.8
    lite16 = DNetDenoiser(SHIPPED["lite"], precision="bf16", chunk=4096)
    assert np.mean(lite16(pts).kept == k_lite) > 0.95


@pytest.mark.slow
def test_bench_denoise_end_to_end(tiny_root, tmp_path):
    a = save_dnet(tmp_path / "a.pt")
    b = save_dnet(tmp_path / "b.pt", LITE)
    out = tmp_path / "bench"
    cmd = [sys.executable, str(REPO / "scripts" / "bench_denoise.py"), f"dataset.root={tiny_root}",
           f"checkpoints=[{a},{b}]", "modes=[onnxruntime/fp32,torch/fp32]", "points=2000", "reps=1",
           "f1.sequences=[00]", "f1.keyframe_distance_m=0.5", "threads=1",
           f"real_kitti.folder={tmp_path / 'absent'}", f"out_dir={out}"]  # fmt: skip
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300,
                       env={**os.environ, "OMP_NUM_THREADS": "1"})  # fmt: skip
    assert p.returncode == 0, p.stderr[-3000:]
    res = json.loads((out / "results.json").read_text())
    dnets = [f"dnet[{n}] {m}/fp32" for n in "ab" for m in ("onnxruntime", "torch")]
    assert list(res["methods"]) == [*dnets, "sor", "ror", "dror"]
    assert res["kitti_maps"] == 0 and res["f1_maps"] == 1
    for name in dnets:
        m = res["methods"][name]
        assert m["points_per_s"] == pytest.approx(res["points"] / (1e-3 * m["total_ms"]))
        assert 0.0 <= m["f1"] <= 1.0 and "kitti_ms_per_keyframe" not in m
    # the two runtimes run the same network: the same decisions on the F1 map
    assert res["methods"][dnets[0]]["f1"] == pytest.approx(res["methods"][dnets[1]]["f1"], abs=0.01)
    assert res["methods"][dnets[2]]["flops_per_point"] == DenoiseNet(LITE).flops_per_point()
    assert res["methods"]["sor"]["recall"] > 0.2  # the tiny map's outliers are isolated
    assert f"| {dnets[3]} |" in (out / "results.md").read_text()
    assert (out / "accuracy_vs_cost.png").stat().st_size > 1000
    bad = subprocess.run([*cmd[:3], f"checkpoints=[{tmp_path / 'nope.pt'}]", f"out_dir={out}2"],
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert bad.returncode == 2 and "nope.pt: no such checkpoint" in bad.stderr


def test_onnxruntime_agrees_with_eager_torch(tiny_root, tmp_path):
    """The ONNX Runtime network gives eager torch's outputs and decisions on a tiny map, also
    for a model without the intensity input (a pruned graph input) and one that reads the
    line-of-sight gap (an extra graph input)."""
    from dlc.denoise.dnet import DNetDenoiser

    pts = _tiny_map(tiny_root)
    small = {"k_small": 4, "k_large": 6, "widths": [8, 16], "lstm_hidden": 8, "head": [8]}
    for i, cfg in enumerate((LITE, DenoiseNetConfig(**small, intensity_feature=False),
                             DenoiseNetConfig(**small, visibility_feature=True))):  # fmt: skip
        ckpt = save_dnet(tmp_path / f"m{i}.pt", cfg, seed=i)
        eager = DNetDenoiser(ckpt, runtime="torch", chunk=512)
        onnx = DNetDenoiser(ckpt, runtime="onnxruntime", chunk=1000)
        ref = eager.model.predict(pts, chunk=512, seed=0)
        out = onnx._onnx.predict(pts, eager.model.sample_neighbors(pts[:, :3], 0), chunk=1000)
        for key in ("points", "disp", "normal", "logit"):
            np.testing.assert_allclose(out[key], ref[key], atol=1e-4, rtol=1e-4)
        a, b = eager(pts), onnx(pts)
        assert np.mean(a.kept == b.kept) > 0.999
    assert DNetDenoiser(ckpt, runtime="auto").runtime == "onnxruntime"
    assert DNetDenoiser(ckpt, runtime="auto", precision="bf16").runtime == "torch"
    with pytest.raises(ConfigError, match="runtime=torch"):
        DNetDenoiser(ckpt, runtime="onnxruntime", precision="bf16")
    with pytest.raises(ConfigError, match="denoiser.runtime"):
        DNetDenoiser(ckpt, runtime="tvm")


def test_bench_slam_realtime_checks():
    """The three keep-up checks read the full pipeline's figures against their targets."""
    from omegaconf import OmegaConf

    from dlc.eval.bench_slam import checks_lines, realtime_checks

    targets = OmegaConf.create(
        {"max_wall_ratio": 1.3, "min_denoised": 0.95, "max_latency_ms": 1000}
    )
    full = {"keyframe_latency_ms_median": 420.0, "denoised_fraction": 1.0}
    checks = realtime_checks(full, 1.12, targets)
    assert all(c["ok"] for c in checks.values())
    slow = realtime_checks({"keyframe_latency_ms_median": 4600.0, "denoised_fraction": 0.08}, 1.1,
                           targets)  # fmt: skip
    assert [c["ok"] for c in slow.values()] == [True, False, False]
    none = realtime_checks({"keyframe_latency_ms_median": None, "denoised_fraction": None}, 1.4,
                           targets)  # fmt: skip
    assert not any(c["ok"] for c in none.values())
    assert checks_lines(slow)[1] == "FAIL denoised_fraction: 0.08 (target >= 0.95)"


def test_denoiser_options_name_the_two_dnets(monkeypatch):
    """denoiser=dnet is the real-time D-Net under ONNX Runtime on a CPU, denoiser=dnet_full the
    paper-size one; both on a GPU when torch sees one."""
    from dlc.eval.script_config import compose_option

    monkeypatch.delenv("DLC_DNET_CKPT", raising=False)
    monkeypatch.delenv("DLC_DNET_FULL_CKPT", raising=False)
    lite, full = compose_option("denoiser", "dnet"), compose_option("denoiser", "dnet_full")
    assert lite.checkpoint == "checkpoints/denoise_net_lite.pt"
    assert full.checkpoint == "checkpoints/denoise_net.pt"
    for node in (lite, full):
        assert node.runtime == "auto" and node.device == "auto" and node.precision == "fp32"


def test_distill_loss_leaves_out_points_without_a_target():
    """NaN teacher logits (single-scan maps) carry no target: the loss is that of the other
    points, and 0 with no gradient when no point has one."""
    s = torch.tensor([0.3, -1.0, 2.0], requires_grad=True)
    t = torch.tensor([1.0, float("nan"), -2.0])
    keep = torch.tensor([True, False, True])
    assert float(distill_loss(s, t)) == pytest.approx(float(distill_loss(s[keep], t[keep])))
    none = distill_loss(s, torch.full((3,), float("nan")))
    none.backward()
    assert float(none) == 0.0 and torch.all(s.grad == 0)


def test_single_scan_maps_get_no_teacher_targets(tiny_root, tmp_path):
    """single_scan_every adds keyframes' own scans as maps; the teacher runs on the multi-scan
    maps only, and a single-scan patch's teacher_logit is NaN (labels alone teach there)."""
    ckpt = save_dnet(tmp_path / "teacher.pt")
    maps = synthetic_maps(tiny_root, ["00"], window=3, stride=2)
    both = synthetic_maps(tiny_root, ["00"], window=3, stride=2, single_scan_every=1)
    assert [k for k, _ in both[: len(maps)]] == [k for k, _ in maps]
    assert len(both) == 2 * len(maps)
    cache = tmp_path / "cache"
    teacher = TeacherLogits(ckpt, cache)
    pcfg = PatchConfig(n_query=32, n_context=96, n_gt=48)
    ds = DenoisePatches(both, LITE, pcfg, patches_per_map=1, cache_dir=cache, teacher=teacher)
    ds.prepare(progress=False)
    scans = [ds.cache.get(k, fn)[0].scans for k, fn in both]
    assert scans[: len(maps)] == [3] * len(maps) and scans[len(maps) :] == [1] * len(maps)
    single_key, single_fn = both[len(maps)]
    single = ds.cache.get(single_key, single_fn)[0]
    assert len(single.points) < len(ds.cache.get(*both[0])[0].points)
    assert not (teacher.folder / f"{single_key}.npy").exists()
    assert (teacher.folder / f"{both[0][0]}.npy").is_file()
    assert torch.isnan(ds[len(maps)]["teacher_logit"]).all()
    assert torch.isfinite(ds[0]["teacher_logit"]).all()
