# The same graph solved in batch with Levenberg-Marquardt (after each loop and at the end).
_target_: dlc.slam.backend.BatchPoseGraphBackend
prior_sigmas: [1.0e-4, 1.0e-4]
odometry_sigmas: [0.002, 0.02]   # rad, m per odometry factor (pipeline=full adds a per-metre term)
robust_kernel: cauchy
robust_scale: 10.0          # Cauchy scale in sigmas: residuals below ~10 sigma count fully
gps_sigma_m: 1.0
imu: null                   # IMU preintegration factors from imu.txt: backend.imu={} (defaults of
                            # dlc.slam.backend.ImuConfig) or backend.imu={accel_noise:0.01,...}
optimize_on_loop: true
max_iterations: 100
