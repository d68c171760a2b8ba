# scripts/bench_neighbors.py: neighbour-search backends on HDL-64-shaped local maps.
defaults:
  - train/denoise/model@dnet: dnet   # radii / k / max_candidates of Denoise-Net
  - geometry/neighbors@geometry.neighbors: kdtree   # resolves dnet.backend (overridden per run)
  - _self_

sizes: [20000, 100000, 500000]   # points of the synthetic local maps
kitti: true                      # also the real scans in ../shared/data when present
kitti_scans: [1, 4]              # local maps of the first 1 and 4 KITTI 00 scans
threads: 2
repeats: 3                       # best of N per measurement (N=1 above 200 k points)
brute_queries: 4000              # brute force runs on this many queries, scaled to all
knn_k: 16
radius: ${dnet.r_small}          # (c) radius search
methods: [octree, ckdtree, pykdtree, o3d_flann, o3d_nns, brute]
o3d_flann_max_points: 100000     # the per-query Python loop of KDTreeFlann on a subset above
radius_max_queries: 100000       # (c) on this many queries (lists of all neighbours), scaled
seed: 0
dnet_e2e: true                   # Denoise-Net predict() end to end with kdtree and octree
dnet_e2e_points: 100000
out_dir: outputs/bench_neighbors/${now:%Y-%m-%d}/${now:%H-%M-%S}

hydra:
  run:
    dir: ${out_dir}
  job:
    chdir: false
