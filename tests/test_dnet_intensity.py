"""D-Net's intensity convention (the intensity contract): exports record ``intensity: unit``,
older checkpoints are taken as unit, another convention is refused, and data of another convention
(values outside [0, 1]) warns once, naming the setting to fix."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import torch

from dlc.checkpoint import INTENSITY_KEY, load_checkpoint, save_checkpoint
from dlc.denoise.dnet import DNetDenoiser
from dlc.errors import DataError
from dlc.models import DenoiseNet
from dlc.train.export import export_dnet

SMALL = dict(widths=[8, 16, 32], lstm_hidden=16, head=[16])


def training_checkpoint(path, intensity_feature: bool = True, **entries):
    """A tiny D-Net training checkpoint (task layout: the network under ``model.``)."""
    torch.manual_seed(0)
    net = DenoiseNet({**SMALL, "intensity_feature": intensity_feature})
    state = {f"model.{k}": v for k, v in net.state_dict().items()}
    save_checkpoint({"model_name": "DenoiseNet", "model_config": net.config_dict(),
                     "model": state, "epoch": 1, **entries}, path)  # fmt: skip
    return path


def street(n=400, top=1.0, seed=0):
    """Ground and a wall (metres), intensities uniform in ``[0, top]``."""
    rng = np.random.default_rng(seed)
    g = np.c_[rng.uniform(-8, 8, n), rng.uniform(-4, 4, n), np.full(n, -1.7)]
    w = np.c_[rng.uniform(-8, 8, n), np.full(n, 4.0), rng.uniform(-1.7, 2, n)]
    xyz = np.r_[g, w]
    return np.c_[xyz, rng.uniform(0, top, len(xyz))].astype(np.float32)


def test_export_records_the_unit_convention(tmp_path):
    src = training_checkpoint(tmp_path / "last.ckpt")
    export_dnet(src, tmp_path / "dnet.pt", calibrate=False)
    exported = load_checkpoint(tmp_path / "dnet.pt")
    assert exported[INTENSITY_KEY] == "unit"
    assert exported["model_config"]["intensity_feature"] is True  # whether it reads them
    assert DNetDenoiser(tmp_path / "dnet.pt").intensity == "unit"


def test_old_checkpoints_are_unit_and_other_conventions_refused(tmp_path):
    old = training_checkpoint(tmp_path / "old.ckpt")  # no record: trained before it existed
    assert INTENSITY_KEY not in load_checkpoint(old)
    assert DNetDenoiser(old).intensity == "unit"
    other = training_checkpoint(tmp_path / "raw.ckpt", intensity="raw255")
    with pytest.raises(DataError, match=r"convention 'raw255'.*'unit' ones \(0-1"):
        DNetDenoiser(other)


def test_out_of_range_intensities_warn_once(tmp_path):
    den = DNetDenoiser(training_checkpoint(tmp_path / "a.ckpt"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # in range: no warning
        den(street(top=1.0))
    said = r"span \[0\.\d+, 25\d\].*sensor\.intensity_scale=255"
    with pytest.warns(UserWarning, match=said) as w:
        den(street(top=255.0))
        den(street(top=255.0, seed=1))
    assert len([m for m in w if "intensities span" in str(m.message)]) == 1


def test_no_warning_when_the_model_ignores_intensity(tmp_path):
    den = DNetDenoiser(training_checkpoint(tmp_path / "b.ckpt", intensity_feature=False))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        den(street(top=255.0))
        den(street(top=1.0)[:, :3])  # xyz only
