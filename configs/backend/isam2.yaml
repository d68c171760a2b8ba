# Incremental GTSAM iSAM2 pose graph: one Pose3 per keyframe, robust loop factors.
_target_: dlc.slam.backend.ISAM2Backend
prior_sigmas: [1.0e-4, 1.0e-4]   # rad, m
odometry_sigmas: [0.002, 0.02]   # rad, m per odometry factor (pipeline=full adds a per-metre term)
robust_kernel: cauchy            # cauchy | huber | tukey | gemanmcclure | dcs | none
robust_scale: 10.0          # Cauchy scale in sigmas: residuals below ~10 sigma count fully
gps_sigma_m: 1.0
imu: null                   # IMU preintegration factors from imu.txt: backend.imu={} (defaults of
                            # dlc.slam.backend.ImuConfig) or backend.imu={accel_noise:0.01,...}
relinearize_threshold: 0.01
extra_updates_on_loop: 3
