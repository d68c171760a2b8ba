# MapClosures (PRBonn, ICRA 2024) via the map-closures package: density maps + ORB + RANSAC.
# Score = RANSAC inliers.
_target_: dlc.loop.mapclosures.MapClosuresDetector
_partial_: true            # a factory: the SLAM stage / evaluation call it with sensor=
density_map_resolution: 0.5   # metres per density-map pixel
density_threshold: 0.05
hamming_distance_threshold: 50
inliers_threshold: 5
num_candidates: 10
min_time_gap_s: 30.0      # candidates are at least this many seconds older than the query
min_travelled_m: 8.0      # and at least this many metres back along the trajectory
heading_tolerance_deg: null  # as published; 45.0 gives it LC-Net's heading check
min_points: 100
top_k: 1
context_m: 0              # trailing context (dlc.loop.context): none; on the Livox validation
                          # sequence 39 F1max is 0.000 alone and with 40 m
refine: false             # as published; true: candidate refinement (dlc.loop.refine)
