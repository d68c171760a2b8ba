"""The noisy-scene benchmark (scripts/bench_noise.py, dlc.eval.noise_benchmark) without running
the pipeline: each sequence's noise read from its meta.yaml, the checks on hand-made results,
the report and the noise-rate plot, reuse of a finished evaluation, the config and the error
for missing sequences."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from omegaconf import OmegaConf

from dlc.errors import ConfigError, DataError
from dlc.eval import noise_benchmark as nb
from dlc.eval.script_config import compose_script
from dlc.eval.sensor_checks import loop_eval_args
from dlc.io.kitti import read_meta

ROOT = Path(__file__).resolve().parents[1]
URBAN = {"_target_": "dlc.sim.worlds.build_urban", "name": "urban", "blocks_x": 2,
         "shop_glass_prob": 0.45, "curtain_glass_prob": 0.08}  # fmt: skip
TARGETS = OmegaConf.create({"min_dnet_f1max": 0.85, "max_clear_change": 0.02})
CLASSICAL = ["dror", "sor", "ror"]


def fake_sequence(tmp_path: Path, name: str, *, weather: dict | None = None, seed: int = 8110,
                  scene: dict | None = None, enabled: bool = True) -> SimpleNamespace:  # fmt: skip
    """A sequence folder with only a simulator-style meta.yaml (what sequence_noise reads)."""
    path = tmp_path / "sequences" / name
    path.mkdir(parents=True)
    noise = {"enabled": enabled, "outlier": {"prob": 0.004}}
    if weather is not None:
        noise["weather"] = {"range_scale_m": 6.0, "max_range_m": 30.0, **weather}
    meta = {"sequence": name, "scene": "urban", "sensor": "hdl64", "seed": seed,
            "route": [[0, 0], [1, 0], [0, 0]], "scene_config": scene or URBAN,
            "sensor_config": {"name": "hdl64", "rows": 64}, "noise": noise}  # fmt: skip
    (path / "meta.yaml").write_text(yaml.safe_dump(meta))
    return SimpleNamespace(meta=read_meta(path / "meta.yaml"), path=path)


def test_noise_is_read_from_meta_yaml(tmp_path):
    clear = nb.sequence_noise(fake_sequence(tmp_path, "110"))
    snow = nb.sequence_noise(fake_sequence(tmp_path, "111", weather={"rate": 0.1}))
    heavy = nb.sequence_noise(fake_sequence(tmp_path, "112", weather={"rate": 0.3}))
    glass = nb.sequence_noise(fake_sequence(
        tmp_path, "116", seed=8116, scene={**URBAN, "shop_glass_prob": 0.95}))  # fmt: skip
    off = nb.sequence_noise(fake_sequence(tmp_path, "118", weather={"rate": 0.2}, enabled=False))
    assert (clear["weather_rate"], clear["glass_dense"], clear["noisy"], clear["kind"]) == (
        0.0, False, False, "clear")  # fmt: skip
    assert (snow["weather_rate"], snow["noisy"], snow["kind"]) == (0.1, True, "weather 0.1")
    assert (glass["glass_dense"], glass["noisy"], glass["kind"]) == (True, True, "glass-dense")
    assert not off["noisy"] and off["weather_rate"] == 0.0  # noise off: no particles drawn
    # one world and route at three rates; the glass-dense street is another world
    assert clear["world"] == snow["world"] == heavy["world"] != glass["world"]
    assert (snow["sensor"], snow["scene"], snow["seed"]) == ("hdl64", "urban", 8110)
    # the scene's defaults (configs/scene/urban.yaml) are not glass-dense
    assert not nb.glass_dense(URBAN) and nb.glass_dense({**URBAN, "curtain_glass_prob": 0.8})


def test_a_sequence_without_meta_yaml_is_refused(tmp_path):
    with pytest.raises(DataError, match="meta.yaml"):
        nb.sequence_noise(SimpleNamespace(meta={}, path=tmp_path))


def _det(**f1: float) -> dict:
    """Detector results: ``lcnet_dnet=0.9`` -> ``{"lcnet+dnet": {"f1_max": 0.9, ...}}``."""
    return {k.replace("_", "+"): {"f1_max": v, "recall_at_1": v} for k, v in f1.items()}


def _slam(**linked: tuple[int, int]) -> dict:
    """Pipeline results: ``dnet=(linked, false)``."""
    return {d: {"accepted": n + f, "true": n, "false": f, "revisits_linked": n, "revisits": 40,
                "ate_rmse_m": 0.1, "map_noise_share": 0.01, "map_mean_distance_m": 0.05}
            for d, (n, f) in linked.items()}  # fmt: skip


def _seq(noisy: bool, detectors: dict, slam: dict | None = None) -> dict:
    kind = "weather 0.1" if noisy else "clear"
    noise = {"noisy": noisy, "kind": kind, "scene": "urban", "sensor": "hdl64", "seed": 1,
             "weather_rate": 0.1 * noisy, "glass_dense": False, "world": "w"}  # fmt: skip
    return {"sensor": "hdl64", "noise": noise, "detectors": detectors, "slam": slam or {}}


def test_checks_pass_and_fail_by_the_rules():
    f1 = dict(lcnet=0.9, scancontext=0.7, lcnet_dnet=0.93, lcnet_dror=0.9, lcnet_sor=0.88,
              lcnet_ror=0.91)  # fmt: skip
    linked = _slam(none=(30, 0), dror=(33, 0), sor=(31, 0), ror=(34, 0), dnet=(34, 0))
    good = _seq(True, _det(**f1), linked)
    # below Scan Context raw, under 0.85 and DROR on D-Net keyframes, fewer links, a false loop
    f1.update(lcnet=0.6, lcnet_dnet=0.84, lcnet_sor=0.8, lcnet_ror=0.7)
    bad = _seq(True, _det(**f1), _slam(dror=(33, 0), sor=(35, 0), dnet=(34, 1)))
    clear_ok = _seq(False, _det(lcnet=0.95, scancontext=0.99, lcnet_dnet=0.935))
    clear_bad = _seq(False, _det(lcnet=0.95, scancontext=0.5, lcnet_dnet=0.92))
    per = {"111": good, "112": bad, "110": clear_ok, "109": clear_bad}  # fmt: skip
    got = nb.checks(per, TARGETS, CLASSICAL)
    by = {s: [c["passed"] for c in got if c["sequence"].startswith(s)] for s in per}
    # raw LC-Net >= Scan Context; D-Net >= 0.85; D-Net above every filter; linked; no false
    assert by == {"111": [True] * 5, "112": [False] * 5, "110": [True], "109": [False]}
    above = next(c for c in got if c["sequence"].startswith("112") and "above" in c["check"])
    assert above["target"] == "> 0.900 (dror)" and above["value"] == pytest.approx(0.84)
    linked = next(c for c in got if c["sequence"].startswith("112") and "links" in c["check"])
    assert linked["target"] == ">= 35 (sor)"
    # the clear sequence is judged only by its rule (Scan Context above LC-Net is no failure)
    assert next(c for c in got if c["sequence"].startswith("110"))["value"] == pytest.approx(0.015)
    # a shorter denoiser list leaves out the checks it cannot decide
    short = _seq(True, _det(lcnet=0.9, scancontext=0.7, lcnet_dnet=0.9), _slam(dnet=(3, 0)))
    names = [c["check"] for c in nb.checks({"111": short}, TARGETS, CLASSICAL)]
    assert len(names) == 3 and not any("above" in n or "links" in n for n in names)
    text = nb.report(per, got)
    assert "| lcnet+dnet | 0.930 | 0.930 |" in text
    assert "| 112 | dnet | 35 | 34 | 1 | 34 / 40 |" in text
    assert "| 110 | hdl64 | urban | clear | 0 | no | clear |" in text and "FAIL" in text


def test_noise_rate_plot_from_one_world_at_several_rates(tmp_path):
    per = {}
    for s, rate in (("110", 0.0), ("111", 0.1), ("112", 0.3)):
        per[s] = _seq(rate > 0, {}, _slam(none=(int(30 - 50 * rate), 0), dnet=(30, 0)))
        per[s]["noise"].update(weather_rate=rate, world="a", seed=8110)
    per["113"] = _seq(True, {}, _slam(dnet=(20, 0)))
    per["113"]["noise"].update(weather_rate=0.2, world="b")
    assert nb.rate_series(per) == {"urban, hdl64, seed 8110": ["110", "111", "112"]}
    png = nb.plot_noise_rates(tmp_path / "noise_rates.png", per)
    assert png is not None and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert png.stat().st_size > 5000
    # the detector level alone (no pipeline run on the world) still gives its panel
    for s, rate in (("110", 0.0), ("111", 0.1), ("112", 0.3)):
        per[s].pop("slam")
        per[s]["detectors"] = _det(lcnet=0.9 - rate, scancontext=0.8, lcnet_dnet=0.95)
    assert nb.rate_series(per) == {}
    assert nb.rate_series(per, "detectors") == {"urban, hdl64, seed 8110": ["110", "111", "112"]}
    png = nb.plot_noise_rates(tmp_path / "detector_rates.png", per)
    assert png is not None and png.stat().st_size > 5000
    assert nb.plot_noise_rates(tmp_path / "none.png", {"113": per["113"]}) is None
    assert not (tmp_path / "none.png").exists()


def test_bench_noise_config_composes():
    cfg = compose_script(
        "bench_noise",
        [
            "sequences=[111]",
            "slam_denoisers=[none,dnet]",
            'loop_eval_overrides=["denoisers=[none,dnet]"]',
        ],
    )
    assert list(cfg.sequences) == [111] and list(cfg.slam_denoisers) == ["none", "dnet"]
    assert list(cfg.loop_eval_overrides) == ["denoisers=[none,dnet]"]
    assert cfg.run == "missing" and cfg.val_sequence == "none" and cfg.slam
    assert cfg.targets.min_dnet_f1max == 0.85 and cfg.targets.max_clear_change == 0.02
    default = compose_script("bench_noise", [])
    assert [str(s) for s in default.sequences] == [str(s) for s in range(110, 118)]
    assert list(default.denoisers) == ["none", "dnet", "dror", "sor", "ror"]
    # the suite the benchmark runs on names the same sequences
    suite = OmegaConf.load(ROOT / "configs" / "suite" / "noise_test.yaml")
    assert suite.root == default.root and sorted(suite.sequences) == list(default.sequences)


def test_missing_sequences_name_the_suite_to_generate(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    cfg = compose_script("bench_noise", ["sequences=[199]", f"out_dir={tmp_path}"])
    with pytest.raises(ConfigError, match=r"\['199'\]: python scripts/make_synthetic.py "
                       r"suite=noise_test"):  # fmt: skip
        nb.run(cfg)


def test_a_finished_evaluation_of_the_same_inputs_is_reused(tmp_path, monkeypatch):
    cfg = compose_script("bench_noise", ["sequences=[111]", "denoisers=[none,dnet]"])
    out = tmp_path / "loop_eval"
    args = loop_eval_args(cfg, tmp_path, ["111"], out, denoisers=["none", "dnet"],
                          extra=["val_sequence=none"])  # fmt: skip
    out.mkdir()
    (out / "results.json").write_text(json.dumps({"results": {"lcnet": {"111": {}}}}))
    ran = []
    monkeypatch.setattr(nb, "run_script", lambda *a: ran.append(a))
    nb.detector_level(cfg, tmp_path, ["111"], out)  # no record of its inputs yet: it runs
    assert len(ran) == 1 and ran[0][0] == "eval_loop_closure" and ran[0][1] == args
    assert nb.detector_level(cfg, tmp_path, ["111"], out) == {"lcnet": {"111": {}}}
    assert len(ran) == 1  # the same command line and checkpoints: reused
    cfg.run = "all"
    nb.detector_level(cfg, tmp_path, ["111"], out)
    assert len(ran) == 2


def test_removal_by_range_counts_by_hand():
    """Two keyframes of four points each (real at 5 m and 30 m, noise at 5 m and 50 m) and a
    denoiser that keeps what lies within 20 m: its shares per band, computed by hand."""
    from dlc.denoise.base import Denoiser
    from dlc.eval.removal_by_range import band_names, kept_by_range, kept_table
    from dlc.io.frame import Frame
    from dlc.io.labels import CLEAN, WEATHER

    class Near(Denoiser):
        name = "near"

        def filter(self, points):
            return np.linalg.norm(points[:, :3], axis=1) < 20.0, None, None

    points = np.array([[5, 0, 0, 0], [30, 0, 0, 0], [0, 5, 0, 0], [0, 50, 0, 0]], np.float32)
    labels = np.array([CLEAN, CLEAN, WEATHER, WEATHER], np.uint32)
    poses = np.stack([np.eye(4), np.eye(4)])
    poses[1, 0, 3] = 3.0  # 3 m apart: two keyframes
    frames = [Frame(index=i, time=float(i), points=points, labels=labels) for i in range(2)]

    class Seq:
        path = "seq"

        def __init__(self):
            self.poses = poses

        def __getitem__(self, i):
            return frames[i]

    out = kept_by_range(Seq(), {"near": Near()}, every=1)
    assert band_names() == ["0-10 m", "10-20 m", "20-40 m", "> 40 m"]
    assert out["points"] == {"clean": [2, 0, 2, 0], "noise": [2, 0, 0, 2]}
    assert out["near"]["clean"] == [1.0, None, 0.0, None]
    assert out["near"]["noise"] == [1.0, None, None, 0.0]
    assert "| near | 100 % | - | 0 % | - | 100 % | - | - | 0 % |" in kept_table(out)
