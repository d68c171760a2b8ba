# python scripts/view_run.py out_dir=RUN_DIR [live=true | connect=URL] [save=FILE.rrd]
# A run folder in rerun (dlc.eval.viewer): trajectory vs ground truth, accepted / rejected
# loops, the map, each keyframe's kept and removed points. Open a saved file: rerun FILE.rrd
out_dir: ???
save: ${out_dir}/run.rrd   # the .rrd written (null: none; then live or connect is needed)
live: false                # also spawn a local viewer (needs a display; saved only without)
connect: null              # or stream to a running viewer, e.g. rerun+http://127.0.0.1:9876/proxy
ground_truth: true         # the dataset of the run's .hydra/config.yaml, for sequence.poses
keyframe_points: true      # keyframes/NNNNNN_{kept,removed}.npy, when the run wrote them
keyframe_stride: 1         # show every n-th keyframe's points

defaults:
  - _self_
  - override hydra/job_logging: stdout   # no .log file in the working directory

hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
