# Local maps of dlc's synthetic sequences (scripts/make_synthetic.py): train 10-18, val 19.
source: synthetic
root: datasets/synthetic_loop   # the long training-side sequences (checkpoints/README.md)
train_sequences: ["10", "11", "12", "13", "14", "15", "16", "17", "18"]
val_sequences: ["19"]
keyframe_distance_m: 2.0   # local maps as pipeline=full builds them: the scans since the last
window: null               #   keyframe (null: a fixed `window` of scans ending at each frame)
stride: 8                  # every 8th keyframe
voxel_m: 0.2               # the pipeline's local-map voxel (configs/pipeline/full.yaml)
sigma_floor: 0.2           # curvature weight of flat regions in L_Geo
max_maps_per_sequence_train: null
max_maps_per_sequence_val: 4
patches_per_map: 1         # samples per map and epoch
val_patches_per_map: 2
cache_dir: datasets/cache/denoise
prepare: true              # build every cached map before training
patch:
  n_query: 384
  n_context: 1152
  n_gt: 576
  noise_centre_prob: 0.3
  views: 2                 # two augmented copies of each patch
  augment: {yaw: true, tilt_deg: 5.0, scale: [0.9, 1.1], jitter_m: 0.005}
