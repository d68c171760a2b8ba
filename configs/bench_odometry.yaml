# python scripts/bench_odometry.py dataset=synthetic dataset.root=datasets/synthetic dataset.sequence=00
# Bare KissICP.register_frame vs the harness (pipeline=odometry), same process, same frames.
defaults:
  - sensor: hdl64       # the sensor's scan correction and odometry defaults, as in run_slam.yaml
  - dataset: kitti
  - odometry: kiss_icp
  - pipeline: odometry
  - _self_

frames: 100           # first N frames (null: all)
repeats: 2            # rounds (bare and harness stepped alternately per frame); fastest counts
threads: 1            # KISS-ICP (TBB) threads, fixed for both
scan_correction: auto
out_dir: outputs/bench_odometry/${now:%Y-%m-%d}/${now:%H-%M-%S}

hydra:
  run:
    dir: ${out_dir}
  job:
    chdir: false
