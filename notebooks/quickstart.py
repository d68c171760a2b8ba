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
# # Quickstart: a tiny synthetic sequence through `pipeline=full`
#
# 1. generate a small noisy sequence with the simulator (`dlc.sim`), in a temporary folder;
# 2. run the full system on it, as `scripts/run_slam.py` does: KISS-ICP odometry, keyframe
#    local maps cleaned by D-Net, LC-Net loop detection, yaw-seeded verification, iSAM2;
# 3. plot the trajectory against the ground truth, the loops of `loops.csv` and the timing of
#    `timing.csv` / `keyframe_timing.csv`.
#
# About half a minute on two CPU cores.

# %%
import tempfile
from pathlib import Path

import hydra
import matplotlib.pyplot as plt
import numpy as np

from dlc.config_path import config_dir
from dlc.eval.run import run_slam
from dlc.io import KittiSequence, read_poses
from dlc.sim import base_config, generate_sequence
from dlc.slam.outputs import KEYFRAME_STEPS, read_keyframes, read_loops

# dlc's plotting modules select matplotlib's file-only Agg backend on import: plots inline again
# %matplotlib inline

REPO = next(p for p in [Path.cwd(), *Path.cwd().parents] if (p / "checkpoints").is_dir())
# generated data and outputs, removed when the kernel exits
TMP = tempfile.TemporaryDirectory(prefix="dlc_quickstart_")
WORK = Path(TMP.name)

# %% [markdown]
# ## 1. A tiny sequence
#
# One lap around a single urban block and one side again (VLP-16 at 5 Hz, 180 azimuth
# samples), so the end revisits the start. The simulator writes KITTI layout plus the noise
# labels, the clean returns and the scene mesh (`python scripts/make_synthetic.py` does the
# same from the command line).

# %%
cfg = base_config(scene={"blocks_x": 1, "blocks_y": 1, "block_size_m": [15.0, 18.0]},
                  sensor="vlp16", frames="route", seed=11,
                  route=[[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0]])
cfg["sensor"].update(columns=180, rate_hz=5.0)
generate_sequence(cfg, WORK / "data", "00", progress=False)
seq = KittiSequence(WORK / "data", "00")
stats = seq.meta["stats"]
print(f"{len(seq)} frames, {stats['path_length_m']} m, {stats['points_per_frame']} points/frame")
print("noise labels:", stats["label_fractions"])

# %% [markdown]
# ## 2. `pipeline=full`
#
# The `run_slam` config composed with Hydra's compose API; the overrides are the command
# line of
#
# ```
# python scripts/run_slam.py dataset=synthetic dataset.root=... pipeline=full \
#     denoiser=dnet loop=lcnet backend=isam2 out_dir=...
# ```
#
# (the checkpoints given as absolute paths, since the notebook may run from `notebooks/`;
# `loop.min_time_gap_s=20`: the lap takes only ~23 s, and the detector's default (candidates
# at least 30 s older, and 8 m back along the path) would hide the revisit; `loop.top_k=3`:
# verify the detector's three best candidates, since in this one small block many keyframes
# look alike; `plots=false`: this notebook draws its own).

# %%
out_dir = WORK / "run"
overrides = [
    "dataset=synthetic", f"dataset.root={WORK / 'data'}", "dataset.sequence=00",
    "sensor=vlp16", "pipeline=full", "denoiser=dnet", "loop=lcnet", "loop.min_time_gap_s=20", "loop.top_k=3",
    "backend=isam2",
    f"denoiser.checkpoint={REPO / 'checkpoints' / 'denoise_net.pt'}",
    f"loop.checkpoint={REPO / 'checkpoints' / 'lc_net.pt'}",
    f"loop.narrow_fov_checkpoint={REPO / 'checkpoints' / 'lc_net_narrow.pt'}",
    f"out_dir={out_dir}", "progress=false", "plots=false",
]
with hydra.initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
    run_cfg = hydra.compose("run_slam", overrides=overrides)
metrics = run_slam(run_cfg, "synthetic")
print(sorted(p.name for p in out_dir.iterdir()))

# %% [markdown]
# ## 3a. Trajectory against the ground truth
#
# `poses_kitti.txt` is in the camera frame of the ground-truth file; `read_poses` with the
# sequence's calibration gives world_T_lidar, the frame of `seq.poses`.

# %%
est = read_poses(out_dir / "poses_kitti.txt", seq.tr)
gt = seq.poses
_, kf_frames = read_keyframes(out_dir / "keyframes.txt")
loops = read_loops(out_dir / "loops.csv")
accepted = [r for r in loops if r.accepted]

fig, ax = plt.subplots(figsize=(6, 6))
ax.plot(gt[:, 0, 3], gt[:, 1, 3], "k-", lw=1.5, label="ground truth")
ax.plot(est[:, 0, 3], est[:, 1, 3], "-", color="tab:blue", label="pipeline=full")
ax.plot(est[kf_frames, 0, 3], est[kf_frames, 1, 3], "o", ms=3, color="tab:orange",
        label="keyframes")
for n, r in enumerate(accepted):
    a, b = r.query_frame, r.candidate_frame
    ax.plot(est[[a, b], 0, 3], est[[a, b], 1, 3], "-", color="tab:red", lw=1.5,
            label="accepted loops" if n == 0 else None)
ax.set(aspect="equal", xlabel="x [m]", ylabel="y [m]",
       title=f"ATE {metrics['ate_rmse_m']:.3f} m, t_err {metrics['t_err_pct']:.2f} %")
ax.legend()
plt.show()

# %% [markdown]
# ## 3b. Loops
#
# Every verified candidate is a row of `loops.csv`: the detector's score and yaw, the
# verification's fitness, accepted or not (and why not), and the ground-truth distance
# between the two keyframes.

# %%
print(f"{len(loops)} candidates verified, {len(accepted)} accepted")
print(f"{'query':>5} {'cand':>5} {'score':>6} {'yaw':>7} {'fitness':>7} {'gt [m]':>7}  verdict")
for r in loops:
    verdict = "accepted" if r.accepted else f"rejected: {r.reason}"
    print(f"{r.query:5d} {r.candidate:5d} {r.score:6.3f} {r.yaw_deg:7.1f} {r.fitness:7.3f} "
          f"{r.gt_distance_m:7.2f}  {verdict}")

fig, ax = plt.subplots(figsize=(6, 3.5))
for ok, color, label in ((True, "tab:green", "accepted"), (False, "tab:red", "rejected")):
    rows = [r for r in loops if r.accepted == ok]
    ax.plot([r.score for r in rows], [r.gt_distance_m for r in rows], "o", color=color,
            label=label)
ax.set(xlabel="LC-Net score", ylabel="ground-truth distance [m]",
       title="verified loop candidates")
ax.legend()
plt.show()

# %% [markdown]
# ## 3c. Timing
#
# `timing.csv`: milliseconds per frame and stage on the scan path; `keyframe_timing.csv`: per
# keyframe, the steps of the background worker (denoise, detect, verify, back end).

# %%
timing = np.genfromtxt(out_dir / "timing.csv", delimiter=",", names=True)
kf_timing = np.genfromtxt(out_dir / "keyframe_timing.csv", delimiter=",", names=True)
stages = [n for n in timing.dtype.names if n not in ("frame", "total")]

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4))
ax1.stackplot(timing["frame"], *[timing[s] for s in stages], labels=stages)
ax1.set(xlabel="frame", ylabel="ms",
        title=f"scan path: median {metrics['ms_per_frame_median']:.1f} ms/frame "
        f"({metrics['hz']:.1f} Hz)")
ax1.legend(loc="upper right", fontsize=8)
bottom = np.zeros(len(kf_timing))
for s in KEYFRAME_STEPS:
    ax2.bar(kf_timing["keyframe"], kf_timing[s], bottom=bottom, label=s)
    bottom += kf_timing[s]
ax2.set(xlabel="keyframe", ylabel="ms", title="keyframe worker")
ax2.legend(fontsize=8)
plt.show()
print("median ms per stage:", {s: round(float(np.median(timing[s])), 2) for s in stages})
print("median ms per keyframe step:",
      {s: round(float(np.median(kf_timing[s])), 1) for s in KEYFRAME_STEPS})

# %% [markdown]
# ## Checks
#
# What this notebook shows, as assertions (so `make test` fails when it stops being true): the
# run finished, closed at least one loop, every accepted loop joins keyframes that are really
# close (ground truth within the 4 m of a true loop), and the trajectory stays within a few
# decimetres of the ground truth over the ~140 m lap.

# %%
assert metrics["status"] == "ok" and accepted
assert all(r.gt_distance_m < 4.0 for r in accepted)
assert metrics["ate_rmse_m"] < 0.5
