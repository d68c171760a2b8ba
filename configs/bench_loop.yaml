# python scripts/bench_loop.py [db_sizes=[500,5000]] [loops=[lcnet,scancontext,mapclosures]]
defaults:
  - sensor: hdl64
  - _self_

root: datasets/synthetic
sequence: "00"
min_distance: 2.0        # keyframe spacing of the source keyframes, metres
sources: 200             # distinct source keyframes, cycled (random yaw + offset) to db size
db_sizes: [500, 5000]    # query time measured at each size; the largest is the database
queries: 20
loops: [lcnet, scancontext, mapclosures]
materialise: false       # true: build every database cloud up front (memory)
threads: 1
progress: true
out_dir: outputs/bench_loop/${now:%Y-%m-%d}/${now:%H-%M-%S}

hydra:
  run:
    dir: ${out_dir}
  job:
    chdir: false
