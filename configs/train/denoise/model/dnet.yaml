# dlc.models.DenoiseNetConfig (DESIGN.md method step 2). Radii in metres.
_target_: dlc.models.denoise_net.DenoiseNetConfig
k_small: 16
k_large: 16
r_small: 0.3
r_large: 1.0
widths: [16, 64, 256]     # per-scale MLP, max-pooled over the neighbours
lstm_hidden: 128          # LSTM over the two scales
head: [128, 64]           # -> displacement (3), normal (3), outlier logit (1)
max_disp: 0.1             # |displacement| bound, metres (tanh)
ray_feature: true         # beyond the paper: (q - p) along the sensor ray
intensity_feature: true   # beyond the paper: intensity of neighbours and point
count_feature: true       # beyond the paper: log #points inside each ball (capped)
range_scale: 50.0
visibility_feature: false # beyond the paper: the point's line-of-sight gap (returns behind glass;
visibility_azimuth_deg: 1.0     #   dlc.geometry.visibility) as a head input, over bins of
visibility_elevation_deg: 0.5   #   these sizes (degrees)
max_candidates: 48        # candidates per query and density level (see neighbors.sample_two_radii)
backend: ${geometry.neighbors.backend}   # neighbour search (configs/geometry/neighbors)
