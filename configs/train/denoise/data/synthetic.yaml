# Local maps of dlc's synthetic sequences (scripts/make_synthetic.py): train 10-18, val 19.
defaults:
  - patches
  - _self_
_target_: dlc.train.denoise_data.SyntheticMaps
root: datasets/synthetic_loop   # the long training-side sequences (checkpoints/README.md)
train_sequences: ["10", "11", "12", "13", "14", "15", "16", "17", "18"]
val_sequences: ["19"]
keyframe_distance_m: 2.0   # local maps as pipeline=full builds them: the scans since the last
window: null               #   keyframe (null: a fixed `window` of scans ending at each frame)
stride: 8                  # every 8th keyframe
max_maps_per_sequence_train: null
max_maps_per_sequence_val: 4
single_scan_every: null   # training: every n-th keyframe map also as its scan alone (experiment=lite_scans)
