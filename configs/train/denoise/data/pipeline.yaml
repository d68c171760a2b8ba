# D-Net data as the pipeline sees its default input: the HDL-64 loop sequences of synthetic.yaml
# (5 Hz, no motion distortion) pooled with suite=pipeline_train (10 Hz with motion distortion,
# so 2 m keyframe maps twice as dense, as on the test suite and a real 10 Hz spinning LiDAR;
# `python scripts/make_synthetic.py suite=pipeline_train`). Validation: 19 and 44.
defaults:
  - patches
  - _self_
_target_: dlc.train.denoise_data.PooledSyntheticMaps
sources:
  - root: datasets/synthetic_loop
    train_sequences: ["10", "11", "12", "13", "14", "15", "16", "17", "18"]
    val_sequences: ["19"]
  - root: datasets/synthetic_pipeline
    train_sequences: ["40", "41", "42", "43", "45", "46", "47", "48"]
    val_sequences: ["44"]
    stride: 2              # keyframe maps do not overlap (the scans since the previous one)
keyframe_distance_m: 2.0   # the pipeline's keyframe rule (configs/pipeline/full.yaml)
window: null
stride: 8
max_maps_per_sequence_train: null
max_maps_per_sequence_val: 4
single_scan_every: null   # training: every n-th keyframe map also as its scan alone (experiment=lite_scans)
