# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # D-Net on one keyframe local map
#
# The shipped Denoise-Net (`checkpoints/denoise_net.pt`) on one local map of a tiny generated
# urban sequence, cut as `pipeline=full` and `scripts/eval_denoise.py` cut it: the scans since
# the previous keyframe (a keyframe every 2 m), merged in the keyframe's LiDAR frame with the
# ground-truth poses, thinned to 0.2 m voxels. The simulator labels every point
# (`dlc.io.labels`: clean, ghost, outlier, mixed pixel), so we can see what D-Net removes by
# label, and sweep its outlier score into a precision-recall curve (`dlc.pr`).
#
# Runs in well under a minute on two CPU cores.

# %%
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from dlc import pr
from dlc.data.denoise_dataset import local_map_windows, sequence_local_map
from dlc.denoise.dnet import DNetDenoiser
from dlc.eval.denoise_metrics import prf, removal_counts
from dlc.geometry.voxel import voxel_downsample_indices
from dlc.io import KittiSequence
from dlc.io.labels import CLEAN, NAMES, is_noise, noise_label
from dlc.sim import base_config, generate_sequence

# dlc's plotting modules select matplotlib's file-only Agg backend on import: plots inline again
# %matplotlib inline

# the checkout: the notebook runs from notebooks/ or from the repository root
REPO = next(p for p in [Path.cwd(), *Path.cwd().parents] if (p / "checkpoints").is_dir())
# generated data and outputs, removed when the kernel exits
TMP = tempfile.TemporaryDirectory(prefix="dlc_denoise_nb_")
WORK = Path(TMP.name)

# %% [markdown]
# ## A tiny sequence
#
# 16 frames (1.6 s) of one small urban block seen by the HDL-64E model the network was
# trained on; glass shop fronts and car windows give reflection ghosts.

# %%
cfg = base_config(scene={"blocks_x": 1, "blocks_y": 1, "block_size_m": [30.0, 35.0]},
                  sensor="hdl64", frames=16, seed=5)
generate_sequence(cfg, WORK, "00", progress=False)
seq = KittiSequence(WORK, "00")
print(len(seq), "frames,", seq.meta["stats"]["label_fractions"])

# %% [markdown]
# ## One local map, as the evaluation cuts it

# %%
windows = local_map_windows(seq, keyframe_distance_m=2.0)  # (keyframe frame, scans) pairs
kf, window = windows[len(windows) // 2]
points, labels, clean = sequence_local_map(seq, kf, window)
keep = voxel_downsample_indices(points, 0.2, np.random.default_rng(kf))
points, labels = points[keep], noise_label(labels[keep])
print(f"keyframe {kf}: {window} scans, {len(points)} points after 0.2 m voxels")
print({NAMES[k]: int((labels == k).sum()) for k in NAMES})

# %% [markdown]
# ## D-Net
#
# A point is removed when its outlier logit exceeds the checkpoint's calibrated threshold; the
# kept points are moved by the predicted displacement. This map carries the simulator's default
# noise, so the threshold is the checkpoint's operating point chosen on such a sequence
# (`synthetic_pipeline`, validation sequence 44); its default one is for real recordings.

# %%
dnet = DNetDenoiser(REPO / "checkpoints" / "denoise_net.pt", backend="auto",
                    operating_point="synthetic_pipeline")
result = dnet(points)
print(f"{result.seconds:.2f} s, kept {result.kept.sum()} of {len(points)} points, "
      f"threshold {dnet.threshold:.3f}")

# %% [markdown]
# ### What it removes, by noise label

# %%
removed = ~result.kept
rows = []
for k, name in NAMES.items():
    sel = labels == k
    rows.append((name, int(sel.sum()), int((removed & sel).sum())))
print(f"{'label':>8} {'points':>7} {'removed':>8} {'removed %':>9}")
for name, n, r in rows:
    print(f"{name:>8} {n:7d} {r:8d} {100 * r / max(n, 1):9.1f}")
noise = is_noise(labels)
scores = prf(removal_counts(result.kept, noise))
print("removal vs noise labels:", {k: round(v, 3) for k, v in scores.items()})

fig, ax = plt.subplots(figsize=(6, 3))
names = [name for name, _, _ in rows]
share = [100 * r / max(n, 1) for _, n, r in rows]
bars = ax.bar(names, share, color=["0.6", "tab:red", "tab:blue", "tab:orange"])
ax.bar_label(bars, labels=[f"{r} of {n}" for _, n, r in rows])
ax.set(ylabel="removed [%]", ylim=(0, 110), title=f"D-Net on keyframe {kf}")
plt.show()

# %% [markdown]
# ### Top view: input by label, D-Net's output

# %%
colors = np.array([[0.6, 0.6, 0.6], [0.9, 0.1, 0.1], [0.1, 0.3, 0.9], [0.95, 0.6, 0.0],
                   [0.6, 0.1, 0.75]])  # clean, ghost, outlier, mixed, weather
lim = np.percentile(np.abs(points[:, :2]), 98)
fig, axes = plt.subplots(1, 2, figsize=(11, 5.5))
views = [("input", points, labels), ("D-Net output", result.points, labels[result.kept])]
for ax, (title, pts, lab) in zip(axes, views, strict=True):
    order = np.argsort(lab)  # noise on top
    ax.scatter(pts[order, 0], pts[order, 1], s=0.5, c=colors[lab[order]], linewidths=0)
    ax.set(title=f"{title} ({len(pts)} points)", xlim=(-lim, lim), ylim=(-lim, lim),
           aspect="equal", xlabel="x [m]", ylabel="y [m]")
handles = [plt.Line2D([], [], ls="", marker="o", color=colors[k], label=name)
           for k, name in NAMES.items()]
fig.legend(handles=handles, loc="lower center", ncol=len(NAMES))
plt.show()

# %% [markdown]
# ## Precision-recall over the outlier score
#
# Every threshold on the outlier logit is one operating point: the points above it are
# removed, precision and recall are counted against the noise labels. The dot is the
# checkpoint's threshold.

# %%
curve = pr.pr_curve(result.score, noise)
ap = pr.area_under(curve)
f1, f1_threshold = pr.max_f1(curve)
fig, ax = plt.subplots(figsize=(5, 4))
ax.plot(curve["recall"], curve["precision"], label=f"D-Net (AP {ap:.3f})")
ax.plot(scores["recall"], scores["precision"], "o", color="tab:red",
        label=f"threshold {dnet.threshold:.2f}: F1 {scores['f1']:.3f}")
ax.set(xlabel="recall (noise removed)", ylabel="precision", xlim=(0, 1), ylim=(0, 1.02),
       title=f"keyframe {kf}: F1max {f1:.3f} at logit {f1_threshold:.2f}")
ax.legend()
plt.show()

# %% [markdown]
# ## Checks
#
# What this notebook shows, as assertions (so `make test` fails when it stops being true):
# every kind of noise is removed at a higher rate than clean points, and ranking by the
# outlier score beats chance by far: its average precision is more than twice that of a
# random ranking (the noise fraction).

# %%
clean_rate = removed[labels == CLEAN].mean()
present = [k for k in NAMES if k != CLEAN and (labels == k).any()]  # no weather here
assert present and all(removed[labels == k].mean() > clean_rate for k in present)
assert ap > 2 * noise.mean()
