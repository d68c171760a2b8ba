# make demo = python scripts/demo.py: the main job on the embedded synthetic default.
# Generates the sequences of suite=demo it runs and LC-Net's validation sequence when missing,
# then evaluates loop closure (Table IV), runs the full system and the baselines with
# the shipped checkpoints and prints Tables I-IV (scripts/make_tables.py), plus the denoising
# evaluation (before/after PNGs). A failed step stops it with exit status 1, naming the step.
dataset_root: datasets/synthetic
# 80: the clear urban demo sequence, where every denoiser gives about the same ATE; 98: the same
# world and drive in heavy falling snow (16 % of the returns are snowflakes), where denoising
# matters. Add "81" (garden) and "82" (corridor) for the other two scenes (longer).
sequences: ["80", "98"]
out_dir: outputs/demo
checkpoints: [checkpoints/denoise_net_lite.pt, checkpoints/denoise_net.pt, checkpoints/lc_net.pt]
# Denoise-Net loss ablations (python train.py denoise -m experiment=ablation loss=...): within the
# time budget the demo evaluates them on denoising quality (step 3) and leaves their SLAM rows of
# Table III to `python scripts/make_tables.py` (skipped here).
ablations:
  abl_no_geo: checkpoints/ablations/denoise_no_geo.pt
  abl_no_rep: checkpoints/ablations/denoise_no_rep.pt
  abl_no_normal: checkpoints/ablations/denoise_no_normal.pt
  abl_no_outlier: checkpoints/ablations/denoise_no_outlier.pt
  abl_full: checkpoints/ablations/denoise_full.pt
# make_tables configurations whose SLAM runs the demo skips for its time budget besides the
# ablations: the paper-size D-Net (~1.5 s per keyframe; denoiser=dnet is its real-time variant).
slow_runs: [den_dnet_full]
# sequence -> make_tables configurations not run on it for the time budget (ten SLAM runs, about
# the eight of the demo when it ran 80 alone): the classical filters of Table III where they
# change nothing, on the clear 80 (they are compared on 98, where the noise is), and on the snowy
# 98 the loop-closure ablation and the baselines, which 80 already shows.
skip_on:
  "80": [den_sor, den_ror, den_dror]
  "98": [ours_wo_loop, kiss_icp, kiss_slam]
# LC-Net's validation sequence: Table IV's operating thresholds are its F1max thresholds. Generated
# when missing, with the parameters of checkpoints/README.md (LC-Net, data): a dlc.sim suite entry.
validation:
  root: datasets/synthetic_loop
  sequence: "19"
  scene: urban
  sensor: hdl64
  sensor_overrides: {rate_hz: 5}   # as the CLI gives it (sensor.rate_hz=5): the same fingerprint
  frames: 600
  seed: 3019
  route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [2, 0], [2, 1], [1, 1], [1, 0], [0, 0]]
  motion_distortion: false
  gps: {enabled: false}
threads: 2
# make_tables' runs at once for the configurations outside Table I (on 98 the classical filters of
# Table III, which report no timing); Table I's, whose ms/frame is reported, always run alone.
# 1 on 2 cores: there two at once took as long as one after the other (98's three filter runs:
# 430 s against 443 s, each run's odometry and keyframe worker already using both cores)
parallel: 1

hydra:
  run:
    dir: ${out_dir}
  job:
    chdir: false
