# python scripts/inspect_data.py dataset=... [sensor=...] [frames=20]
# What the pipeline will assume about a recording (dlc.eval.inspect_data), before a long run.
defaults:
  - sensor: hdl64          # the sensor= a run would use (auto: inferred from the scans)
  - dataset: kitti
  - odometry: kiss_icp     # its deskew setting
  - _self_
  - override hydra/job_logging: stdout   # no .log file in the working directory

frames: 20                 # scans read (the first N)
scan_correction: auto      # as run_slam.yaml
keyframes: {distance_m: 2.0, rotation_deg: 15.0}   # the keyframe rule of configs/pipeline/full.yaml

hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
