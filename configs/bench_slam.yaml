# python scripts/bench_slam.py dataset=synthetic dataset.sequence=00 denoiser=dnet loop=lcnet
# pipeline=odometry vs pipeline=full on the same frames, one process; prints the ratio.
defaults:
  - run_slam
  - override pipeline: full
  - override dataset: synthetic
  - override denoiser: dnet
  - override loop: lcnet
  - _self_

frames: 300           # first N frames (null: all)
repeats: 2            # rounds of (odometry, full); the fastest of each counts
threads: 2            # torch / KISS-ICP threads, fixed for both
realtime: true        # play frames back at the sensor rate (live sensor) instead of flat out
max_backlog: 1        # keyframe worker budget: skip denoising while > 1 keyframe waits (null: never)
targets:              # the keyframe stage keeps up with the sensor (real-time D-Net), checked on the full pipeline
  max_wall_ratio: 1.3     # wall time / odometry's
  min_denoised: 0.95      # fraction of keyframes denoised
  max_latency_ms: 1000    # median keyframe latency (hand-over to done)
out_dir: outputs/bench_slam/${now:%Y-%m-%d}/${now:%H-%M-%S}
progress: false
plots: false
