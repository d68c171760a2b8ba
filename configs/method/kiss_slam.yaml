# KISS-SLAM (PyPI kiss-slam): KISS-ICP + MapClosures loop closure + pose-graph optimisation.
# Odometry settings come from the `odometry` group (same front end as every method); the keys
# below are kiss_slam.config.KissSLAMConfig fields, with the package's defaults.
# A factory (_partial_): called with the KISS-ICP settings of the `odometry` group.
_target_: dlc.slam.baselines.KissSlamFrontEnd
_partial_: true
_convert_: all
local_mapper:
  voxel_size: 0.5
  splitting_distance: 100.0   # m of travel per local map (loop closures are between local maps)
loop_closer:
  overlap_threshold: 0.4
pose_graph_optimizer:
  max_iterations: 10
