# The standard evaluation set. Urban test sequences follow KITTI's loop structure:
#   00 many same-direction revisits, 02 long with few loops, 05 several loops,
#   08 revisits only in the opposite direction; garden 60 and corridor 70 (the paper's cases);
#   training sequences 10-19 on other seeds (random routes, all three scenes).
# Sizes: hdl64 at 64 x 512 rays, ~1.4 MB per frame (velodyne + labels + timestamps + clean).
name: default
root: datasets/synthetic
sequences:
  "00":
    scene: urban
    seed: 1000
    frames: 550
    scene_overrides: {block_size_m: [45.0, 60.0]}
    route: [[0, 0], [2, 0], [2, 1], [0, 1], [0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [2, 0], [2, 1]]
  "02":
    scene: urban
    seed: 1002
    frames: 450
    scene_overrides: {blocks_x: 5, blocks_y: 4, block_size_m: [45.0, 60.0]}
    route: [[0, 0], [3, 0], [3, 1], [0, 1], [0, 0], [1, 0]]
  "05":
    scene: urban
    seed: 1005
    frames: 450
    scene_overrides: {block_size_m: [40.0, 55.0]}
    route: [[1, 0], [2, 0], [2, 2], [1, 2], [1, 0], [2, 0], [2, 1], [0, 1], [0, 2], [2, 2]]
  "08":
    scene: urban
    seed: 1008
    frames: 380
    scene_overrides: {block_size_m: [45.0, 60.0]}
    route: [[0, 1], [2, 1], [2, 2], [3, 2], [3, 1], [2, 1], [0, 1]]
  "60":
    scene: garden
    seed: 1060
    frames: 300
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [2, 0], [2, 1], [1, 1], [1, 0]]
  "70":
    scene: corridor
    seed: 1070
    frames: 300
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [2, 0], [2, 1], [1, 1], [1, 0]]
  "10": {scene: urban, seed: 2010, frames: 30}
  "11": {scene: urban, seed: 2011, frames: 30}
  "12": {scene: urban, seed: 2012, frames: 30}
  "13": {scene: urban, seed: 2013, frames: 30}
  "14": {scene: urban, seed: 2014, frames: 30}
  "15": {scene: urban, seed: 2015, frames: 30}
  "16": {scene: garden, seed: 2016, frames: 30}
  "17": {scene: garden, seed: 2017, frames: 30}
  "18": {scene: corridor, seed: 2018, frames: 30}
  "19": {scene: corridor, seed: 2019, frames: 30}
