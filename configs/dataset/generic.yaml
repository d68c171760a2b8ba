# A folder of .bin / .pcd / .ply scans (natural sort), optional LiDAR-frame poses (KITTI rows or TUM).
_target_: dlc.io.GenericFolderSequence
path: ???
poses: null
times: null
poses_format: auto      # auto | kitti | tum
nonfinite: raise
allow_empty: false
skip_bad_frames: false
max_bad_frames: 0.05    # skipping: the run fails past this fraction of unreadable frames
scan_period_s: 0.1
