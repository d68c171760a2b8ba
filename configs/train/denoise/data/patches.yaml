# Patch settings shared by every map source (dlc.train.denoise_data.DenoiseData); included by
# synthetic.yaml and paris.yaml, not a data source by itself.
voxel_m: 0.2               # the pipeline's local-map voxel (configs/pipeline/full.yaml)
sigma_floor: 0.2           # curvature weight of flat regions in L_Geo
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
