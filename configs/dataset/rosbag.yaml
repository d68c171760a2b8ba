# A ROS 1 .bag or a ROS 2 bag folder (sqlite3 or MCAP): the sensor_msgs/PointCloud2 messages of
# one topic, stamped from their headers; optional LiDAR-frame poses (KITTI rows or TUM).
# A user's own recording: the sensor is inferred from the scans (sensor=auto) unless
# sensor=NAME says which it is (configs/sensor).
defaults:
  - override /sensor@_global_.sensor: auto

_target_: dlc.io.RosbagSequence
path: ???
topic: null             # null: the bag's only PointCloud2 topic
poses: null             # ground truth, world_T_lidar: KITTI 3x4 rows (one per frame) or TUM
poses_format: auto      # auto (12 columns: kitti, 8: tum) | kitti | tum
poses_max_dt_s: 0.05    # TUM: largest gap between a frame's stamp and its nearest pose
# the sensor's raw intensity scale, divided out to [0, 1] (dlc.io.intensity): the sensor
# group's (auto without one) | auto | 1 | 255 | 65535 | raw (the message's values, no contract)
intensity_scale: ${oc.select:sensor.intensity_scale,auto}
time_field: auto        # per-point time: auto (t, time, timestamp, offset_time) | none | a name
nonfinite: drop         # drop (organised clouds mark missing returns with NaN) | raise
allow_empty: false
skip_bad_frames: false  # the SLAM pipeline skips unreadable frames and interpolates their poses
max_bad_frames: 0.05    # skipping: the run fails past this fraction of unreadable frames
