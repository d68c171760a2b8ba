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
# # LC-Net on a revisit pair
#
# The shipped LC-Net (`checkpoints/lc_net.pt`) on a tiny generated loop: one lap around an
# urban block, half a lap more in the same direction, then one side back the other way. For
# one revisit pair we compute the OverlapNet overlap of the two scans (`dlc.loop.overlap`), the
# network's overlap score, and its yaw against the ground truth while the query scan is
# turned; then the precision-recall curve of the detector over every keyframe
# (`dlc.eval.loop_detection`, `dlc.eval.loop_metrics`), as `scripts/eval_loop_closure.py`
# scores it.
#
# Runs in well under a minute on two CPU cores.

# %%
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from dlc.eval.loop_detection import keyframes_from_ground_truth, run_detector
from dlc.eval.loop_ground_truth import distance_ground_truth
from dlc.eval.loop_metrics import judge, pr_curve, sequence_metrics
from dlc.geometry.se3 import inverse, make_pose, rotz, transform_points
from dlc.io import KittiSequence
from dlc.keyframes import Keyframe
from dlc.loop.lcnet import LCNetDetector
from dlc.loop.overlap import overlap, relative_yaw, wrap_angle
from dlc.loop.range_image import gt_projection_for, sequence_sensor
from dlc.sim import base_config, generate_sequence

# dlc's plotting modules select matplotlib's file-only Agg backend on import: plots inline again
# %matplotlib inline

REPO = next(p for p in [Path.cwd(), *Path.cwd().parents] if (p / "checkpoints").is_dir())
CHECKPOINT = REPO / "checkpoints" / "lc_net.pt"
# generated data and outputs, removed when the kernel exits
TMP = tempfile.TemporaryDirectory(prefix="dlc_lcnet_nb_")
WORK = Path(TMP.name)

# %% [markdown]
# ## A tiny loop sequence
#
# HDL-64E at 5 Hz without motion distortion, as LC-Net's training sequences
# (`checkpoints/README.md`), 180 azimuth samples to keep it small. The route visits the grid
# corners of one block: east, north, west, south, east and north again (same direction), then
# south (opposite direction).

# %%
route = [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [1, 1], [1, 0]]
cfg = base_config(scene={"blocks_x": 1, "blocks_y": 1, "block_size_m": [15.0, 18.0]},
                  sensor={"columns": 180, "rate_hz": 5.0}, frames="route", route=route,
                  seed=21, motion_distortion=False)
generate_sequence(cfg, WORK, "00", progress=False)
seq = KittiSequence(WORK, "00")
sensor = sequence_sensor(seq, {})  # the simulator's sensor, from meta.yaml
print(len(seq), "frames,", seq.meta["stats"]["path_length_m"], "m")

# %% [markdown]
# ## Keyframes and loop ground truth
#
# A keyframe every 2 m of ground-truth motion, its cloud the keyframe scan. A candidate is a
# true loop when it lies within 4 m, is more than 10 s older than the query (the lap takes
# about 20 s; the evaluation's 30 s is for real drives) and more than 8 m back along the path.

# %%
keyframes = keyframes_from_ground_truth(seq, min_distance=2.0, progress=False)
ids = np.array([k.frame_index for k in keyframes])
poses = np.stack([k.pose for k in keyframes])
times = np.array([k.time for k in keyframes])
gt = distance_ground_truth(ids, poses, times, max_distance=4.0, min_time_gap=10.0)
directions = np.array([gt.direction(i) for i in range(len(keyframes))])
print(len(keyframes), "keyframes;", int(gt.has_loop.sum()), "have a loop:",
      int((directions == "same").sum()), "same-direction,",
      int((directions == "opposite").sum()), "opposite-direction")

fig, ax = plt.subplots(figsize=(5, 5))
xy = poses[:, :2, 3]
ax.plot(xy[:, 0], xy[:, 1], "-", color="0.6", lw=1)
for d, color in (("same", "tab:green"), ("opposite", "tab:purple")):
    sel = directions == d
    ax.plot(xy[sel, 0], xy[sel, 1], "o", ms=4, color=color, label=f"{d}-direction revisit")
ax.set(aspect="equal", xlabel="x [m]", ylabel="y [m]", title="keyframes (ground truth)")
ax.legend()
plt.show()

# %% [markdown]
# ## One revisit pair
#
# The first opposite-direction revisit and its nearest true loop candidate: the scans in the
# query frame (candidate moved by the ground-truth relative pose), the overlap of the two
# range images (the fraction of the query's pixels whose ranges the candidate reproduces
# within 1 m), and LC-Net's overlap probability and yaw for the pair.

# %%
q = int(np.flatnonzero(directions == "opposite")[0])
pos = gt.positives[q]
c = int(pos[np.argmin(np.linalg.norm(poses[pos, :3, 3] - poses[q, :3, 3], axis=1))])
query_T_cand = inverse(poses[q]) @ poses[c]
projection = gt_projection_for(seq, sensor, None, None)
ov = overlap(keyframes[q].cloud(), keyframes[c].cloud(), query_T_cand, projection)
gt_yaw = float(relative_yaw(poses[q], poses[c]))

# a database of the candidate alone, searchable for any later query (no time or travel gap);
# the network's own yaw and score, without the registration of candidate refinement
pair = LCNetDetector(CHECKPOINT, sensor=sensor, min_time_gap_s=0.0, min_travelled_m=0.0,
                     refine=False)
pair.add(keyframes[c])
(found,) = pair.query(keyframes[q], k=1)
print(f"query keyframe {q} (frame {ids[q]}), candidate {c} (frame {ids[c]}): "
      f"{np.linalg.norm(query_T_cand[:3, 3]):.2f} m apart, overlap {ov:.2f}")
print(f"LC-Net: overlap probability {found.score:.3f}, yaw {np.degrees(found.yaw):.1f} deg "
      f"(ground truth {np.degrees(gt_yaw):.1f} deg)")

qp = keyframes[q].cloud()
cp = transform_points(query_T_cand, keyframes[c].cloud()[:, :3])
fig, ax = plt.subplots(figsize=(6, 6))
ax.scatter(qp[:, 0], qp[:, 1], s=0.3, c="tab:blue", label=f"query {q}")
ax.scatter(cp[:, 0], cp[:, 1], s=0.3, c="tab:orange", label=f"candidate {c} (GT pose)")
ax.set(aspect="equal", xlim=(-30, 30), ylim=(-30, 30), xlabel="x [m]", ylabel="y [m]",
       title=f"overlap {ov:.2f}, LC-Net {found.score:.2f}")
ax.legend(markerscale=20)
plt.show()

# %% [markdown]
# ### Yaw: predicted vs ground truth
#
# Turning the query scan by `theta` about z turns the pair's relative yaw by `theta`: the
# ground truth becomes `gt_yaw + theta`. LC-Net's yaw comes from the circular correlation of
# the two range images' column features, so it should follow (4 deg bins).

# %%
thetas = np.radians(np.arange(-180, 180, 30))
pred = []
for theta in thetas:
    turned = qp.copy()
    turned[:, :3] = transform_points(make_pose(rotz(theta), [0, 0, 0]), qp[:, :3])
    kf = Keyframe.of_cloud(q, poses[q] @ make_pose(rotz(-theta), [0, 0, 0]), turned,
                           time=keyframes[q].time)
    pred.append(pair.query(kf, k=1)[0].yaw)
truth = wrap_angle(gt_yaw + thetas)
err = np.degrees(np.abs(wrap_angle(np.array(pred) - truth)))
fig, ax = plt.subplots(figsize=(5, 4))
ax.plot(np.degrees(truth), np.degrees(pred), "o")
ax.plot([-180, 180], [-180, 180], "--", color="0.6")
ax.set(xlabel="ground-truth yaw [deg]", ylabel="LC-Net yaw [deg]",
       title=f"median |error| {np.median(err):.1f} deg")
plt.show()

# %% [markdown]
# ## Precision-recall over the keyframes
#
# Every keyframe queries the database of the earlier ones (those at least 10 s older, the
# ground truth's gap above, and the default 8 m back along the path) and is then added. The
# top-1 candidate is correct when it is a true loop; sweeping the score threshold gives the
# PR curve (recall over the queries that have a loop).

# %%
detector = LCNetDetector(CHECKPOINT, sensor=sensor, min_time_gap_s=10.0)
det = run_detector(detector, keyframes, progress=False)
correct, has_loop = judge(det, gt)
curve = pr_curve(det.score, correct, has_loop)
metrics = sequence_metrics(det, gt, threshold=None)
print({k: metrics[k] for k in ("queries", "loops", "f1_max", "auc", "recall_at_1")})
print("by direction:", metrics["by_direction"])

fig, ax = plt.subplots(figsize=(5, 4))
ax.step(curve["recall"], curve["precision"], where="post")
ax.set(xlabel="recall", ylabel="precision", xlim=(0, 1.02), ylim=(0, 1.02),
       title=f"LC-Net: F1max {metrics['f1_max']:.3f}, AUC {metrics['auc']:.3f}")
plt.show()

# %% [markdown]
# ## Checks
#
# What this notebook shows, as assertions (so `make test` fails when it stops being true): the
# revisit pair overlaps and LC-Net calls it a loop; its yaw follows the turned query within two
# 4-degree bins; and over the keyframes it finds most loops at its first guess (a random
# earlier keyframe is a true loop for only a few percent of the queries).

# %%
assert ov > 0.3 and found.score > 0.5
assert np.median(err) < 8.0
assert metrics["recall_at_1"] > 0.5 and metrics["auc"] > 0.5
