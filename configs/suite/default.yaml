# The standard evaluation set: hdl64 at 64 x 320 rays (~0.85 MB per frame for velodyne + labels
# + timestamps + clean); test sequences last as long as their route (frames: route).
# Revisits = within 5 m and more than 30 s apart.
# Urban test sequences follow KITTI's loop structure:
#   00  a lap, half a lap again, a detour and the same street again: the most same-direction
#       revisit frames, in two closures
#   02  the longest drive, one late same-direction revisit
#   05  several loops: a same-direction lap, then a U-turn and streets driven backwards
#   08  revisits only in the opposite direction (out, around a block, back the same streets)
# garden 60 and corridor 70 (the paper's two cases, smaller extents; suite=paper has the full
# ones) close one same-direction loop; training sequences 10-19 use other seeds, random routes.
name: default
root: datasets/synthetic
sequences:
  "00":
    scene: urban
    seed: 1000
    frames: route
    scene_overrides: {block_size_m: [30.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [1, 1], [2, 1], [2, 0], [1, 0], [1, 1]]
  "02":
    scene: urban
    seed: 1002
    frames: route
    scene_overrides: {blocks_x: 5, blocks_y: 4, block_size_m: [35.0, 50.0]}
    route: [[0, 0], [2, 0], [2, 1], [0, 1], [0, 0], [1, 0]]
  "05":
    scene: urban
    seed: 1005
    frames: route
    scene_overrides: {block_size_m: [30.0, 40.0]}
    route: [[1, 0], [2, 0], [2, 1], [1, 1], [1, 0], [2, 0], [2, 1], [2, 0]]
  "08":
    scene: urban
    seed: 1008
    frames: route
    scene_overrides: {block_size_m: [30.0, 40.0]}
    route: [[0, 1], [1, 1], [2, 1], [2, 2], [1, 2], [1, 1], [0, 1]]
  "60":
    scene: garden
    seed: 1060
    frames: route
    scene_overrides: {block_size_m: [25.0, 35.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0]]
  "70":
    scene: corridor
    seed: 1070
    frames: route
    scene_overrides: {block_size_m: [20.0, 30.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0]]
  "10": {scene: urban, seed: 2010, frames: 20}
  "11": {scene: urban, seed: 2011, frames: 20}
  "12": {scene: urban, seed: 2012, frames: 20}
  "13": {scene: urban, seed: 2013, frames: 20}
  "14": {scene: urban, seed: 2014, frames: 20}
  "15": {scene: urban, seed: 2015, frames: 20}
  "16": {scene: garden, seed: 2016, frames: 20}
  "17": {scene: garden, seed: 2017, frames: 20}
  "18": {scene: corridor, seed: 2018, frames: 20}
  "19": {scene: corridor, seed: 2019, frames: 20}
