# KISS-ICP scan-to-map odometry (dlc.slam.odometry.KissOdometry). Defaults = KISS-ICP's own,
# unless the sensor group sets its own under sensor.odometry (configs/sensor/livox_avia.yaml).
_target_: dlc.slam.odometry.KissOdometry
max_range_m: ${oc.select:sensor.odometry.max_range_m,100.0}   # KISS-ICP's 100 m | auto: from
                            # the scans' ranges (sensor=auto's default, dlc.slam.odometry_range)
min_range_m: 0.0
voxel_size_m: null          # null: max_range_m / 100 (KISS-ICP's rule)
max_points_per_voxel: 20
deskew: auto                # true | false | auto: from per-point timestamps unless the scans are
                            # already motion-compensated (meta.yaml; dlc's simulator output)
max_num_iterations: 500
convergence_criterion: 1.0e-4
max_num_threads: 0          # 0: all cores (TBB)
initial_threshold_m: 2.0
min_motion_th_m: 0.1
fixed_threshold_m: null
imu: false                  # true: gyro (imu.txt) as rotation prior and for deskewing
min_points: 100             # fewer points: not registered, pose predicted (constant velocity)
pose_reference: frame_time  # frame_time (ground-truth convention) | sweep_end (KISS-ICP raw)
replay: false               # false | record | true: register every scan / and save the poses /
                            # replay saved poses of the same scans and settings when there are
                            # (a replayed run reports no ms/frame; dlc.slam.odometry_replay)
replay_cache: datasets/cache/odometry   # the saved poses, one .npz per sequence and settings
