"""dlc.checkpoint: training vs exported layouts, the one model. prefix rule, clear refusals,
the content hash (the damage cases are in test_reliability_checkpoints.py)."""

import pytest
import torch
from torch import nn

from dlc.checkpoint import (
    HASH_KEY,
    atomic_save,
    check_model_name,
    content_hash,
    export_weights,
    load_checkpoint,
    load_network_weights,
    network_state,
    save_checkpoint,
)
from dlc.errors import DataError


class Net(nn.Module):
    def __init__(self):
        super().__init__()
        self.lin = nn.Linear(3, 2)
        self.register_buffer("scale", torch.tensor([2.0]))


class TaskLike(nn.Module):
    """What a training task saves: the network under ``model.`` plus task entries."""

    def __init__(self):
        super().__init__()
        self.model = Net()
        self.register_buffer("loss_weight", torch.tensor([0.5]))


def test_network_state_takes_the_model_part_of_a_task():
    torch.manual_seed(0)
    task = TaskLike()
    state = network_state(task.state_dict())
    assert sorted(state) == ["lin.bias", "lin.weight", "scale"]  # loss_weight dropped
    assert torch.equal(state["lin.weight"], task.model.lin.weight)
    own = task.model.state_dict()
    assert network_state(own).keys() == own.keys()  # a network's own state: unchanged


def test_export_round_trip_is_exact(tmp_path):
    torch.manual_seed(0)
    task = TaskLike().double()
    ck = {"model_name": "net", "model_config": {"width": 2}, "model": task.state_dict(),
          "optimizer": {"state": {}}, "epoch": 3, "metrics": {"val/loss": 0.5},
          "config": {"lr": 1e-3}}  # fmt: skip
    save_checkpoint(ck, tmp_path / "last.ckpt")
    assert not list(tmp_path.glob(".*.tmp"))
    small = export_weights(tmp_path / "last.ckpt", tmp_path / "net.pt", extra={"note": "x"})
    loaded = load_checkpoint(tmp_path / "net.pt")
    assert "optimizer" not in loaded and loaded["note"] == "x" and loaded["epoch"] == 3
    assert loaded[HASH_KEY] == small[HASH_KEY] == content_hash(loaded)  # export hashes too
    assert all(v.dtype == torch.float32 for v in loaded["model"].values())  # fp32 weights
    assert loaded["model"].keys() == small["model"].keys() == Net().state_dict().keys()
    for path in (tmp_path / "last.ckpt", tmp_path / "net.pt"):  # both layouts load
        net = Net()
        load_network_weights(net, load_checkpoint(path), path)
        torch.testing.assert_close(net.lin.weight, task.model.lin.weight.float(), rtol=0, atol=0)


def test_refusals_name_the_problem(tmp_path):
    with pytest.raises(DataError, match="model 'lc_net', not 'DenoiseNet'"):
        check_model_name({"model_name": "lc_net"}, "DenoiseNet", tmp_path / "x.pt")
    check_model_name({}, "DenoiseNet", tmp_path / "x.pt")  # no stored name: accepted
    with pytest.raises(DataError, match="does not exist"):
        load_checkpoint(tmp_path / "missing.pt")
    atomic_save({"weights": {}}, tmp_path / "other.pt")
    with pytest.raises(DataError, match="no 'model' state dict"):
        load_checkpoint(tmp_path / "other.pt")
    bad = {"model": {"lin.weight": torch.zeros(5, 3), "lin.bias": torch.zeros(2)}}
    want = r"missing keys \['scale'\]; shape mismatch \['lin.weight: checkpoint \(5, 3\) vs model"
    with pytest.raises(DataError, match=want):
        load_network_weights(Net(), bad, tmp_path / "bad.pt")


def test_legacy_checkpoint_without_hash_loads_with_a_warning(tmp_path):
    torch.manual_seed(0)
    atomic_save({"format": "dlc-ckpt-1", "model": Net().state_dict()}, tmp_path / "old.pt")
    with pytest.warns(UserWarning, match="old.pt: checkpoint of format dlc-ckpt-1 without a"):
        ck = load_checkpoint(tmp_path / "old.pt")
    assert HASH_KEY not in ck and sorted(ck["model"]) == ["lin.bias", "lin.weight", "scale"]
