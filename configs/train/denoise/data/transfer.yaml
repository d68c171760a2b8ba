# D-Net data for real recordings (the real-data checks of scripts/bench_real.py): every training-side suite pooled, so that
# the network sees five sensors, 5 and 10 Hz, with and without motion distortion, clear and
# falling snow / rain, default and low ghost rates, and (augmented per view) intensities of
# any gain and response curve:
#   synthetic_loop 10-18 (HDL-64, 5 Hz), suite=pipeline_train 40-48 (HDL-64, 10 Hz, distorted),
#   suite=sensors 20-34 (five sensors, 5 Hz), suite=weather 83-92 (five sensors, 10 Hz, snow /
#   rain and low-noise clear sequences, 72-77 heavy snowfall); validation 19, 44, 35-39, 93,
#   94, 78.
#   python scripts/make_synthetic.py suite=pipeline_train / suite=sensors / suite=weather
# Strides and caps give ~490 training maps, about half of them the HDL-64 under the simulator's
# default noise (a pool with a quarter of them, strides 24 / 8, lost 0.03 synthetic F1); about
# 45 s per epoch for the paper-size model on 2 cores.
defaults:
  - patches
  - _self_
_target_: dlc.train.denoise_data.PooledSyntheticMaps
sources:
  - root: datasets/synthetic_loop
    train_sequences: ["10", "11", "12", "13", "14", "15", "16", "17", "18"]
    val_sequences: ["19"]
    stride: 16
  - root: datasets/synthetic_pipeline
    train_sequences: ["40", "41", "42", "43", "45", "46", "47", "48"]
    val_sequences: ["44"]
    stride: 4
  - root: datasets/synthetic_sensors
    train_sequences: ["20", "21", "22", "23", "24", "25", "26", "27", "28", "29", "30", "31",
                      "32", "33", "34"]
    val_sequences: ["35", "36", "37", "38", "39"]
    max_maps_per_sequence_train: 6
    max_maps_per_sequence_val: 2
  - root: datasets/synthetic_weather
    train_sequences: ["83", "84", "85", "86", "87", "88", "89", "90", "91", "92", "72", "73",
                      "74", "75", "76", "77"]
    val_sequences: ["93", "94", "78"]
    max_maps_per_sequence_train: 12
keyframe_distance_m: 2.0   # the pipeline's keyframe rule (configs/pipeline/full.yaml)
window: null
stride: 8
max_maps_per_sequence_train: null
max_maps_per_sequence_val: 4
single_scan_every: null   # training: every n-th keyframe map also as its scan alone (experiment=lite_scans)
patch:
  # a real driver's intensities may be a tenth of the simulator's reflectance (a VLP-32C's
  # 0-255 read as /255: real surfaces around 0.03) or twice it: gains over that whole range
  intensity_augment: {enabled: true, gain: [0.05, 2.0]}
