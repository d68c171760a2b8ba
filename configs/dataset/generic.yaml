# A folder of .bin / .pcd / .ply scans (natural sort), optional LiDAR-frame poses (KITTI rows or TUM).
# A user's own recording: the sensor is inferred from the scans (sensor=auto) unless
# sensor=NAME says which it is (configs/sensor).
defaults:
  - override /sensor@_global_.sensor: auto

_target_: dlc.io.GenericFolderSequence
path: ???
poses: null
times: null
poses_format: auto      # auto | kitti | tum
# the scans' raw intensity scale, divided out to [0, 1] (dlc.io.intensity): the sensor group's
# (auto without one) | auto | 1 | 255 | 65535 | raw (the file's values, no contract)
intensity_scale: ${oc.select:sensor.intensity_scale,auto}
# per-point time (.pcd / .ply): auto (t, time, timestamp, offset_time) | none | a field name;
# ns or s, relative or absolute (from the scan's earliest point): dlc.io.point_time
time_field: auto
nonfinite: drop         # drop (organised clouds mark missing returns with NaN; one warning) | raise
allow_empty: false
skip_bad_frames: false
max_bad_frames: 0.05    # skipping: the run fails past this fraction of unreadable frames
scan_period_s: 0.1
