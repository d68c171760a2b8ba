# Patch settings shared by every map source (dlc.train.denoise_data.DenoiseData); included by
# synthetic.yaml and paris.yaml, not a data source by itself.
voxel_m: 0.2               # the pipeline's local-map voxel (configs/pipeline/full.yaml)
sigma_floor: 0.2           # curvature weight of flat regions in L_Geo
patches_per_map: 1         # samples per map and epoch
val_patches_per_map: 2
cache_dir: datasets/cache/denoise
prepare: true              # build every cached map before training
teacher: null              # a D-Net checkpoint to distil (its logits on each map: soft targets)
patch:
  n_query: 384
  n_context: 1152
  n_gt: 576
  noise_centre_prob: 0.3
  views: 2                 # two augmented copies of each patch
  augment: {yaw: true, tilt_deg: 5.0, scale: [0.9, 1.1], jitter_m: 0.005}
  # Intensity augmentation per view (dlc.data.augment.IntensityAugmentConfig), so that D-Net
  # cannot lean on one sensor's intensity semantics (reflectivity or raw return strength): off by default (the patches are
  # then the same, bit for bit, as without it); on: data.patch.intensity_augment.enabled=true.
  # The geometry of the views does not change with it (drawn from a child generator).
  intensity_augment:
    enabled: false
    prob: 0.8                  # chance that a view is augmented at all
    dropout_prob: 0.1          # the whole channel one constant (a sensor without intensity):
    dropout_zero_prob: 0.5     #   0 this often, else uniform in [0, 1]; nothing else then
    gain: [0.5, 2.0]           # else a global gain (log-uniform) ...
    gamma: [0.5, 2.0]          # ... then i -> i ** gamma (log-uniform) ...
    patches: [0, 4]            # ... then this many balls (count uniform) ...
    patch_radius_m: [0.5, 3.0] # ... of this radius (m, uniform) ...
    patch_gain: [0.3, 3.0]     # ... with their own gain (log-uniform); all clipped to [0, 1]
    ghost_prob: 0.0            # then, this often, the reflection ghosts' own gain ...
    ghost_gain: [0.1, 1.0]     # ... log-uniform (dlc.data.augment.darken_ghosts)
