# python scripts/eval_odometry.py est=RUN/poses_kitti.txt gt=ROOT/poses/00.txt [out=metrics.json]
# Both files in the same frame convention; KITTI 3x4 rows or TUM (t x y z qx qy qz qw).
est: ???
gt: ???
format: auto          # auto (TUM for .tum / 8 columns) | kitti | tum
frame_period_s: 0.1   # KITTI speed bins only
out: null             # write the metrics as JSON here
plot: null            # write error_vs_distance / trajectory PNGs with this prefix

defaults:
  - _self_
  - override hydra/job_logging: stdout   # no .log file in the working directory

hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
