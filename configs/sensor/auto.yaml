# sensor=auto: the range-image projection (beams, vertical field of view) is inferred from the
# first keyframe's elevation angles (dlc.loop.range_image.RangeProjection.infer). Loop closure
# and evaluation only; the simulator needs a real sensor.
name: auto
auto: true
max_range_m: 100.0
# Intensity: readers divide the raw values by this scale into [0, 1] (dlc.io.intensity), here
# inferred from the first readable scan (max <= 1: 1, <= 255: 255, else 65535) and logged; a
# number fixes it (most Velodyne, Hesai and Livox drivers: 255, Ouster: 65535).
intensity_scale: auto
# Odometry: KISS-ICP's range (and so its map voxel, range / 100) from the recording's own
# ranges (dlc.slam.odometry_range: 2.5 x the 90th percentile, 20-100 m); a number fixes it
# (odometry.max_range_m=60). scripts/inspect_data.py prints the distribution and the choice.
odometry:
  max_range_m: auto
