"""A finished benchmark run is reused only with the same script, overrides and weights: a
checkpoint replaced under the same path (a new shipped lc_net.pt) makes it run again."""

from __future__ import annotations

from pathlib import Path

from dlc.eval.run_reuse import (
    code_digest,
    file_digest,
    kitti_data,
    record_inputs,
    run_inputs,
    same_inputs,
)


def test_a_replaced_checkpoint_or_another_override_is_not_the_same_run(tmp_path: Path):
    repo = tmp_path / "repo"
    (repo / "checkpoints" / "ablations").mkdir(parents=True)
    shipped = repo / "checkpoints" / "lc_net.pt"
    shipped.write_bytes(b"weights v1")
    (repo / "checkpoints" / "README.md").write_text("not weights")
    own = tmp_path / "mine.ckpt"
    own.write_bytes(b"user weights")
    args = ["dataset=synthetic", f"loop.checkpoint={own}"]
    out = tmp_path / "run"
    out.mkdir()
    assert not same_inputs(out, run_inputs("run_slam", args, repo))  # nothing recorded yet
    inputs = run_inputs("run_slam", args, repo)
    assert set(inputs["weights"]) == {str(shipped.resolve()), str(own.resolve())}
    assert inputs["weights"][str(own.resolve())] == file_digest(own)
    record_inputs(out, inputs)
    assert same_inputs(out, run_inputs("run_slam", args, repo))
    assert not same_inputs(out, run_inputs("run_slam", [*args, "loop.top_k=1"], repo))
    assert not same_inputs(out, run_inputs("run_baseline", args, repo))
    shipped.write_bytes(b"weights v2")  # same path, new weights
    assert not same_inputs(out, run_inputs("run_slam", args, repo))
    # a baseline reads no weights: only its overrides count
    record_inputs(out, run_inputs("run_baseline", args, repo, weights=False))
    shipped.write_bytes(b"weights v3")
    assert same_inputs(out, run_inputs("run_baseline", args, repo, weights=False))


def test_changed_defaults_code_or_data_is_not_the_same_run(tmp_path: Path):
    """A default changed in configs/ or the code, or a sequence written again under the same
    name, makes the run go again: the overrides alone are the same."""
    repo = tmp_path / "repo"
    (repo / "configs" / "pipeline").mkdir(parents=True)
    (repo / "dlc").mkdir()
    config = repo / "configs" / "pipeline" / "full.yaml"
    config.write_text("verification_target: denoised\n")
    (repo / "dlc" / "stage.py").write_text("X = 1\n")
    data = kitti_data(tmp_path / "data", "80")
    (data[0] / "velodyne").mkdir(parents=True)
    scan = data[0] / "velodyne" / "000000.bin"
    scan.write_bytes(b"\0" * 16)
    out = tmp_path / "run"
    out.mkdir()

    def inputs() -> dict:
        code_digest.cache_clear()
        return run_inputs("run_slam", ["pipeline=full"], repo, weights=False, data=data)

    record_inputs(out, inputs())
    assert same_inputs(out, inputs())
    config.write_text("verification_target: unfiltered\n")
    assert not same_inputs(out, inputs())
    record_inputs(out, inputs())
    (repo / "dlc" / "stage.py").write_text("X = 2\n")
    assert not same_inputs(out, inputs())
    record_inputs(out, inputs())
    data[1].parent.mkdir()
    data[1].write_text("1 0 0 0 0 1 0 0 0 0 1 0\n")  # a pose file appears
    assert not same_inputs(out, inputs())
    record_inputs(out, inputs())
    scan.write_bytes(b"\1" * 32)  # generated again: new size and time
    assert not same_inputs(out, inputs())
