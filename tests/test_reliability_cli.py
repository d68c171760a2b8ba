"""One error style: a user-caused error from any script or ``train.py`` is one line
``error: <what>: <problem and the fix>`` on stderr with exit status 2, no traceback (unless
``DLC_DEBUG=1``); and ``make demo`` is whole or fails, naming the step."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from dlc.cli import check_folder, user_error
from dlc.config_path import config_dir
from dlc.errors import ConfigError, DataError
from dlc.eval import demo
from dlc.eval.run_reuse import record_inputs
from dlc.io.kitti import write_scan, write_times

REPO = Path(__file__).resolve().parents[1]
NOT_WRITABLE = Path("/sys/dlc_reliability_out")  # sysfs: no one may create folders there


def tiny_kitti(root: Path, meta: str | None = None) -> Path:
    """Two scans in KITTI layout (``sequences/00``), optionally with a ``meta.yaml``."""
    seq = root / "sequences" / "00"
    rng = np.random.default_rng(0)
    for k in range(2):
        write_scan(seq / "velodyne" / f"{k:06d}.bin", rng.uniform(-5, 5, (50, 4)))
    write_times(seq / "times.txt", np.array([0.0, 0.1]))
    if meta is not None:
        (seq / "meta.yaml").write_text(meta)
    return root


def run(cmd: list[str], cwd: Path, debug: bool = False) -> subprocess.CompletedProcess:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
    env.pop("DLC_DEBUG", None)
    if debug:
        env["DLC_DEBUG"] = "1"
    return subprocess.run(
        [sys.executable, *cmd], capture_output=True, text=True, env=env, cwd=cwd, timeout=120
    )


# id, command, what the one stderr line must name; ``{data}``: a tiny valid dataset,
# ``{bad_meta}``: one whose meta.yaml is broken, ``{tmp}``: a folder, ``{run}``: a new out_dir
CASES = [
    ("bad dataset path", ["scripts/run_slam.py", "dataset=synthetic", "dataset.root={tmp}/nope",
                          "out_dir={run}"],
     ["{tmp}/nope/sequences/00", "does not exist", "set dataset.root"]),
    ("bad override key", ["scripts/run_slam.py", "dataset.nope=1", "out_dir={run}"],
     ["dataset.nope: no such setting", "+dataset.nope=1"]),
    ("added key the reader does not take", ["scripts/run_slam.py", "dataset=synthetic",
                                            "+dataset.foo=1", "out_dir={run}"],
     ["dataset: ", "unexpected keyword argument 'foo'"]),
    ("bad group option", ["scripts/run_slam.py", "dataset=nope", "out_dir={run}"],
     ["dataset=nope: no such option", "kitti", "synthetic"]),
    ("bad option in a sweep", ["scripts/run_slam.py", "-m", "dataset=synthetic,nope"],
     ["dataset=nope: no such option"]),
    ("override syntax", ["scripts/eval_odometry.py", "est=[1"], ["est=[1:", "override"]),
    ("nonfinite=ignore", ["scripts/run_slam.py", "dataset=synthetic", "dataset.root={data}",
                          "dataset.nonfinite=ignore", "out_dir={run}"],
     ["dataset.nonfinite='ignore'", "raise or drop"]),
    ("broken meta.yaml", ["scripts/run_slam.py", "dataset=synthetic", "dataset.root={bad_meta}",
                          "out_dir={run}"],
     ["{bad_meta}/sequences/00/meta.yaml: line 2", "not valid YAML", "mapping values"]),
    ("unwritable out_dir", ["scripts/run_slam.py", f"out_dir={NOT_WRITABLE}"],
     [f"out_dir={NOT_WRITABLE}", "cannot write in /sys", "writable"]),
    ("out_dir under a file", ["scripts/eval_loop_closure.py", "out_dir={tmp}/file.txt/run"],
     ["out_dir={tmp}/file.txt/run", "{tmp}/file.txt is a file"]),
    ("train.py missing data root", ["train.py", "denoise", "data.root={tmp}/nope",
                                    "out_dir={run}"],
     ["{tmp}/nope/sequences/10", "does not exist"]),
    ("train.py unknown task", ["train.py", "nope"], ["unknown task 'nope'", "denoise"]),
]  # fmt: skip


@pytest.fixture(scope="module")
def places(tmp_path_factory) -> dict[str, Path]:
    tmp = tmp_path_factory.mktemp("cli")
    (tmp / "file.txt").write_text("a regular file\n")
    return {
        "tmp": tmp,
        "data": tiny_kitti(tmp / "data"),
        "bad_meta": tiny_kitti(tmp / "bad_meta", meta="scene: urban\nsensor: hdl64: 2\n"),
    }


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_user_error_is_one_line_with_exit_2(case, places, tmp_path):
    _, cmd, expected = case
    names = {**places, "run": tmp_path / "run"}
    proc = run([str(REPO / arg) if arg.endswith(".py") else arg.format(**names) for arg in cmd],
               cwd=tmp_path)  # fmt: skip
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr[-2000:]
    for text in expected:
        assert text.format(**names) in lines[0]
    assert "Traceback" not in proc.stderr and "HYDRA_FULL_ERROR" not in proc.stderr


def test_dlc_debug_shows_the_traceback(places, tmp_path):
    script = str(REPO / "scripts/run_slam.py")
    cmd = [script, "dataset=synthetic", f"dataset.root={places['tmp']}/nope",
           f"out_dir={tmp_path / 'run'}"]  # fmt: skip
    proc = run(cmd, cwd=tmp_path, debug=True)
    assert proc.returncode == 1
    assert "Traceback (most recent call last)" in proc.stderr
    assert "dlc.errors.DataError" in proc.stderr and "kitti.py" in proc.stderr


def test_user_error_unwraps_hydra_and_leaves_bugs_alone():
    from hydra.errors import InstantiationException

    def wrapped(inner: Exception) -> InstantiationException:
        try:
            try:
                raise inner
            except Exception as err:
                raise InstantiationException("Error in call to target 'x'") from err
        except InstantiationException as outer:
            return outer

    assert user_error(wrapped(DataError("/d/meta.yaml", "broken"))) == "/d/meta.yaml: broken"
    assert user_error(wrapped(ConfigError("a=b: use c"))) == "a=b: use c"
    assert user_error(wrapped(KeyError("bug"))) is None
    assert user_error(FileNotFoundError(2, "No such file", "/x/y.txt")) == "/x/y.txt: No such file"


def test_check_folder_refuses_a_file_in_the_path_and_accepts_a_new_folder(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(ConfigError, match=r"out_dir=.*/f/a/b: .*/f is a file"):
        check_folder("out_dir", tmp_path / "f" / "a" / "b")
    check_folder("out_dir", tmp_path / "new" / "run")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"]  # the check leaves nothing


# ---- make demo: whole or fails ------------------------------------------------------------


def demo_config(tmp_path: Path):
    cfg = OmegaConf.load(config_dir() / "demo.yaml")
    cfg.out_dir = str(tmp_path / "demo")
    cfg.validation.root = str(tmp_path / "synthetic_loop")
    return cfg


def test_demo_generates_the_missing_validation_sequence(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(demo, "generate_sequence", lambda *a, **k: calls.append((a, k)))
    cfg = demo_config(tmp_path)
    assert demo.ensure_validation_sequence(cfg, threads=2)
    (seq_cfg, root, name), kwargs = calls[0]
    assert (root, name, kwargs) == (tmp_path / "synthetic_loop", "19", {"threads": 2})
    # checkpoints/README.md, LC-Net: sequence 19 of datasets/synthetic_loop
    assert seq_cfg["scene"]["_target_"].endswith("build_urban")
    assert seq_cfg["route"] == [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [2, 0], [2, 1],
                                [1, 1], [1, 0], [0, 0]]  # fmt: skip
    assert (seq_cfg["frames"], seq_cfg["seed"]) == (600, 3019)
    assert seq_cfg["sensor"]["name"] == "hdl64" and seq_cfg["sensor"]["rate_hz"] == 5
    assert seq_cfg["motion_distortion"] is False and seq_cfg["gps"]["enabled"] is False
    assert seq_cfg["imu"] == demo.base_config()["imu"]  # everything else the simulator default
    (tmp_path / "synthetic_loop" / "sequences" / "19").mkdir(parents=True)
    assert not demo.ensure_validation_sequence(cfg, threads=2) and len(calls) == 1


def test_demo_stops_naming_the_failed_step(tmp_path):
    """The loop-closure step's script fails (exit 2): the demo exits 1 naming that step."""
    code = f"""
import subprocess, sys
from functools import partial
from pathlib import Path
from dlc.cli import script_main
from dlc.eval import demo
def fake_run(args, **kwargs):
    failing = args[1].endswith("eval_loop_closure.py")
    return subprocess.CompletedProcess(args, 2 if failing else 0)
demo.subprocess.run = fake_run
demo.generate_data = lambda cfg: {{}}
sys.argv = ["demo.py", "out_dir={tmp_path / "demo"}"]
script_main("demo", partial(demo.run, scripts=Path({str(REPO / "scripts")!r})))
"""
    proc = run(["-c", code], cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr[-2000:]
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("error: demo step '3/5 loop-closure evaluation (Table IV)' failed")
    assert "eval_loop_closure.py" in last and "exited with 2" in last
    assert "Table IV: n/a" not in proc.stdout and not (tmp_path / "demo" / "tables").exists()


def test_demo_fails_when_a_table_run_did_not_finish(tmp_path, monkeypatch):
    """make_tables exits 0 but a run Tables I-III need has no ``status: ok``: step 4 fails."""
    ran = []
    monkeypatch.setattr(demo, "generate_data", lambda cfg: {})
    monkeypatch.setattr(demo, "run_step", lambda title, args, repo: ran.append(title) or 0.0)
    cfg = demo_config(tmp_path)
    loop_eval = tmp_path / "demo" / "runs" / "loop_closure"
    loop_eval.mkdir(parents=True)
    (loop_eval / "table.md").write_text("| LC-Net |\n")
    (loop_eval / "results.json").write_text(json.dumps({"sequences": ["80", "98"]}))
    overrides = demo.loop_eval_overrides(cfg, tmp_path / "demo", "[80,98]")
    record_inputs(loop_eval, demo.loop_eval_inputs(cfg, overrides, REPO))
    with pytest.raises(demo.StepFailed) as failed:
        demo.run(cfg, scripts=REPO / "scripts")
    assert ran == ["4/5 full system, baselines, Tables I-IV"]  # step 3 reused its table
    assert "4/5 full system" in str(failed.value.code) and "ours_full on 98" in failed.value.code
    assert "abl_no_geo" not in failed.value.code  # skipped configurations are documented n/a
    assert "kiss_slam on 80" in failed.value.code and "kiss_slam on 98" not in failed.value.code


def test_demo_reruns_a_loop_evaluation_of_other_inputs(tmp_path, monkeypatch):
    """Step 3 reuses an evaluation only when it recorded the same inputs: without a record, or
    with another LC-Net checkpoint in the record, Table IV is evaluated again."""
    ran = []
    monkeypatch.setattr(demo, "generate_data", lambda cfg: {})
    monkeypatch.setattr(demo, "run_step", lambda title, args, repo: ran.append(title) or 0.0)
    monkeypatch.setattr(demo, "unfinished_runs", lambda cfg, out, sequences: [])
    monkeypatch.setattr(demo, "print_outputs", lambda cfg, out, sequences: None)
    cfg = demo_config(tmp_path)
    loop_eval = tmp_path / "demo" / "runs" / "loop_closure"
    loop_eval.mkdir(parents=True)
    (loop_eval / "table.md").write_text("| LC-Net |\n")
    (loop_eval / "results.json").write_text(json.dumps({"sequences": ["80", "98"]}))
    demo.run(cfg, scripts=REPO / "scripts")  # no record: evaluated again, then recorded
    assert ran[0] == "3/5 loop-closure evaluation (Table IV)"
    ran.clear()
    demo.run(cfg, scripts=REPO / "scripts")
    assert "3/5 loop-closure evaluation (Table IV)" not in ran  # same inputs: reused
    record = json.loads((loop_eval / "inputs.json").read_text())
    record["weights"][str(REPO / "checkpoints" / "lc_net.pt")] = "another LC-Net"
    (loop_eval / "inputs.json").write_text(json.dumps(record))
    ran.clear()
    demo.run(cfg, scripts=REPO / "scripts")
    assert ran[0] == "3/5 loop-closure evaluation (Table IV)"


def test_demo_reruns_a_loop_evaluation_without_every_sequence(tmp_path):
    """Step 3 reuses an evaluation only when its results.json covers every demo sequence (an
    older demo's, on 80 alone, would leave Table IV without 98)."""
    path = tmp_path / "loop_closure"
    path.mkdir()
    (path / "table.md").write_text("| LC-Net |\n")
    assert not demo.loop_eval_done(path, ["80", "98"])  # no results.json
    (path / "results.json").write_text(json.dumps({"sequences": ["80"]}))
    assert not demo.loop_eval_done(path, ["80", "98"])
    assert demo.loop_eval_done(path, ["80"])
