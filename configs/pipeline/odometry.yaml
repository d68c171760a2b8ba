# pipeline=odometry: bare KISS-ICP through the harness: odometry -> keyframes -> outputs.
# Later pipelines add stages (denoiser -> loop detector -> back end): each entry of `stages`
# is a `_target_` to a dlc.slam.stage.Stage subclass, run in order on every frame/keyframe.
name: odometry
keyframes:
  distance_m: 2.0       # new keyframe after this much translation ...
  rotation_deg: 15.0    # ... or this much rotation since the last one
  local_map: false      # build local maps (off: nothing consumes them in bare odometry)
  voxel_size_m: 0.2     # local-map voxel size
stages: []
