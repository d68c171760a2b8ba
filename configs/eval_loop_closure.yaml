# python scripts/eval_loop_closure.py dataset=kitti dataset.root=ROOT sequences=[00,02,05,08] \
#     loops=[lcnet,scancontext,mapclosures] denoisers=[none,dnet]
# python scripts/eval_loop_closure.py dataset=synthetic        (our suite: 00/02/05/08/60/70)
defaults:
  - sensor: hdl64          # range-image projection (LC-Net, overlap GT); sensor=auto infers it
  - dataset: synthetic
  - _self_

sequences: auto            # auto: those of 00/02/05/08/60/70 that exist under dataset.root
val_sequence: auto         # operating threshold = F1max threshold here (auto: 19, else 06)
val_root: auto             # where val_sequence lives; auto: simulator data -> synthetic_val_root,
                           # else dataset.root (KITTI: 06); or a path
synthetic_val_root: datasets/synthetic_loop   # LC-Net's training-side sequences (10-19)
# Per-sensor operating thresholds (val_sequence=auto on simulator data): a test sequence recorded
# with one of these sensors (its meta.yaml) is scored at the F1max threshold of that sensor's
# validation sequence under sensor_val_root (configs/suite/sensors.yaml; never a test sequence;
# a list pools the queries of several); any other sensor (hdl64) at val_sequence's.
sensor_val_root: datasets/synthetic_sensors
sensor_val_sequences: {vlp16: "35", vlp32c: "36", ouster64: "38", livox_avia: ["39", "58"]}
# Method lists: each entry is an option of the config group, composed by Hydra
# (dlc.eval.script_config.compose_option); on the command line loops=[a,b] denoisers=[a,b].
loops: [lcnet, scancontext, mapclosures]   # options of configs/loop
denoisers: [none]          # options of configs/denoiser, e.g. [none,dnet] (none: clouds as read)
# Per denoiser, merged into its option: the keyframes here are single scans, so D-Net removes at
# its checkpoint's single-scan operating point (chosen for the loop detector on validation
# sequences: scripts/calibrate_keyframe_denoiser.py); {} for the thresholds of the local maps.
denoiser_overrides:
  dnet: {operating_point: single_scan}
lcnet_checkpoint: null     # LC-Net weights (null: configs/loop/lcnet.yaml's checkpoints/lc_net.pt)
loop_overrides: {}         # per detector, e.g. +loop_overrides.scancontext.num_candidates=25
# Candidate exclusion, set on every detector (before loop_overrides; configs/loop/*.yaml have
# the same defaults) and used by the ground truth below: a candidate is older than the query
# by at least min_time_gap_s seconds and min_travelled_m metres of travel along the keyframes.
min_time_gap_s: 30.0
min_travelled_m: 8.0       # twice the 4 m loop radius: standing still never makes a loop
sensor_from_meta: true     # simulator sequences: the sensor recorded in meta.yaml wins

keyframes:
  min_distance: 2.0        # a keyframe every 2 m of ground-truth motion
  every: null              # or every k-th frame
  max_keyframes: null
  local_map_frames: 1      # scans per keyframe cloud (1 = the keyframe scan)

gt:
  criterion: distance      # distance | overlap (OverlapNet, > overlap_threshold)
  max_distance: 4.0        # metres between keyframe positions
  min_time_gap: ${min_time_gap_s}      # seconds: a loop is more than this older than the query
  min_travelled_m: ${min_travelled_m}  # and more than this many metres of travel back
  overlap_threshold: 0.3
  search_radius: 15.0
  rows: null               # overlap grid; null: half the beams x half the azimuth samples
  cols: null

cache_dir: datasets/cache/loop_gt
progress: true
out_dir: outputs/eval_loop_closure/${now:%Y-%m-%d}/${now:%H-%M-%S}

hydra:
  run:
    dir: ${out_dir}
  job:
    chdir: false
