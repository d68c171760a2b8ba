# Loop verification by multi-scale point-to-plane ICP (Open3D), seeded with the detector's yaw.
_target_: dlc.slam.verification.LoopVerifier
method: open3d
voxel_size_m: 0.5
max_correspondence_m: [3.0, 1.0, 0.5]
inlier_distance_m: 0.5
min_fitness: 0.7            # chosen on validation sequence 19 (scripts/calibrate_verification.py)
min_structure_fitness: 0.8  # inlier fraction of wall/pole points (the ground matches anywhere)
structure_max_abs_nz: 0.7
max_rmse_m: 0.3
min_distinctiveness: 0.1  # reject alignments of the structure points that still hold moved
                          # 3 m along their weakest direction (0: off; the column is in loops.csv).
                          # Chosen on validation 19/100/104 (every denoiser, verification_target
                          # unfiltered): false accepted loops 0-0.048, true ones 0.145 and above
max_translation_m: 3.8     # registered keyframe distance (m) above which no loop is accepted:
                           # the 4 m loop radius less the registration's distance error
                           # (up to 0.2 m on validation sequences 35/38/39/58)
min_points: 100
max_iterations: null   # 30 for open3d, 500 for kiss
sensor_thresholds: true   # a sensor config's verification.<method> thresholds replace these (false: as given)
