# KISS-ICP with the gyro of imu.txt as rotation prior and for deskewing (LiDAR-inertial).
defaults:
  - kiss_icp
  - _self_
imu: true
