# Scan Context (Kim & Kim 2018), dlc.loop.scancontext. Score = 1 - column-shift cosine distance.
_target_: dlc.loop.scancontext.ScanContextDetector
_partial_: true            # a factory: the SLAM stage / evaluation call it with sensor=
num_rings: 20
num_sectors: 60           # 6 deg yaw resolution
max_range: 80.0           # metres
lidar_height: 2.0         # added to z so bin heights are positive (metres)
num_candidates: 10        # ring-key kd-tree shortlist
min_time_gap_s: 30.0      # candidates are at least this many seconds older than the query
min_travelled_m: 8.0      # and at least this many metres back along the trajectory
heading_tolerance_deg: null  # as published; 45.0 gives it LC-Net's heading check
min_points: 100           # fewer returns: no descriptor
top_k: 1
context_m: 0              # trailing context (dlc.loop.context): none; on the Livox validation
                          # sequence 39 it lowers F1max (keyframe alone 0.302, 30 m 0.163,
                          # 40 m 0.149)
refine: false             # as published; true: candidate refinement (dlc.loop.refine)
