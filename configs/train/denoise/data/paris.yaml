# Paris-rue-Madame (the paper's training set): tiles with injected noise (dlc.data.augment).
defaults:
  - patches
  - _self_
_target_: dlc.train.denoise_data.ParisMaps
train_files: ["${oc.env:PARIS_ROOT,datasets/paris}/GT_Madame1_2.ply"]
val_files: ["${oc.env:PARIS_ROOT,datasets/paris}/GT_Madame1_3.ply"]
tile_size_m: 20.0
sensor_height_m: 2.0
max_tiles: null
noise: {outlier_frac: 0.02, ghost_frac: 0.03, mixed_frac: 0.01, range_sigma_m: 0.02}
