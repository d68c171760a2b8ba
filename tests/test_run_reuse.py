"""A finished benchmark run is reused only with the same script, overrides and weights: a
checkpoint replaced under the same path (a new shipped lc_net.pt) makes it run again."""

from __future__ import annotations

from pathlib import Path

from dlc.eval.run_reuse import file_digest, record_inputs, run_inputs, same_inputs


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
