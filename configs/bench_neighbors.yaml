# scripts/bench_neighbors.py: neighbour-search backends on HDL-64-shaped local maps.
defaults:
  - train/denoise/model@dnet: dnet   # radii / k / max_candidates of Denoise-Net
  - geometry/neighbors@geometry.neighbors: kdtree   # resolves dnet.backend (overridden per run)
  - scene@map.scene: urban       # the synthetic maps: dlc.sim.local_map of this sequence config
  - sensor@map.sensor: hdl64
  - noise@map.noise: default
  - _self_

sizes: [20000, 100000, 500000]   # points of the synthetic local maps
map:                             # sequence config of the synthetic maps (dlc.sim.local_map)
  seed: ${seed}
  sensor:
    columns: 2000                # a real HDL-64E at 10 Hz
  max_frames: 50                 # sweeps merged at most (about 1 m apart)
kitti: true                      # also the real scans in ../shared/data when present
kitti_scans: [1, 4]              # local maps of the first 1 and 4 KITTI 00 scans
threads: 2                       # also OMP/MKL/OpenBLAS_NUM_THREADS of torch and Open3D
repeats: 3                       # best of N per measurement (N=1 above 200 k points)
brute_queries: 4000              # brute force runs on this many queries, scaled to all
knn_k: 16
radius: ${dnet.r_small}          # (c) radius search
methods: [octree, ckdtree, pykdtree, nanoflann, o3d_flann, o3d_nns, brute]   # pykdtree, nanoflann: pip install -e .[bench]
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
