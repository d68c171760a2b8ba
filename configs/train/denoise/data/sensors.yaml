# Sensor-agnostic D-Net data (for recordings of other sensors): the HDL-64 loop sequences of synthetic.yaml pooled with
# the multi-sensor suite (configs/suite/sensors.yaml: vlp16, vlp32c, hdl64, ouster64,
# livox_avia in urban / garden / corridor; `python scripts/make_synthetic.py suite=sensors`).
# Caps keep the pool near the default profile's ~250 maps (about 45 s per epoch on 2 cores).
defaults:
  - patches
  - _self_
_target_: dlc.train.denoise_data.PooledSyntheticMaps
sources:
  - root: datasets/synthetic_loop
    train_sequences: ["10", "11", "12", "13", "14", "15", "16", "17", "18"]
    val_sequences: ["19"]
    stride: 16
  - root: datasets/synthetic_sensors
    train_sequences: ["20", "21", "22", "23", "24", "25", "26", "27", "28", "29", "30", "31",
                      "32", "33", "34"]
    val_sequences: ["35", "36", "37", "38", "39"]
    max_maps_per_sequence_train: 12
    max_maps_per_sequence_val: 2
keyframe_distance_m: 2.0   # the pipeline's keyframe rule (configs/pipeline/full.yaml)
window: null
stride: 8
max_maps_per_sequence_train: null
max_maps_per_sequence_val: 4
single_scan_every: null   # training: every n-th keyframe map also as its scan alone (experiment=lite_scans)
