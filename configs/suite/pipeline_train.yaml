# Training-side sequences recorded as the pipeline's default input is: the HDL-64 at its 10 Hz
# with motion distortion (the test suite's conditions; synthetic_loop 10-19 are 5 Hz without
# distortion, so their 2 m keyframe maps hold half the scans). Used by D-Net's data=pipeline
# (pooled with synthetic_loop); never evaluated on. Seeds 6000 + id, used by no other suite;
# ids 40-44 collide with no other suite.
#   python scripts/make_synthetic.py suite=pipeline_train      (~3,700 frames, about a minute)
#   training 40-43 and 45-48 (urban x4, garden x2, corridor x2), validation 44 (urban) and 49
#   (corridor: glass ghosts in a third or more of a map, where D-Net is weakest)
name: pipeline_train
root: datasets/synthetic_pipeline
sequences:
  "40":
    scene: urban
    seed: 6040
    frames: route
    scene_overrides: {blocks_x: 3, blocks_y: 3, block_size_m: [32.0, 45.0]}
    route: [[0, 0], [1, 0], [1, 1], [2, 1], [2, 2], [1, 2]]
  "41":
    scene: urban
    seed: 6041
    frames: route
    scene_overrides: {blocks_x: 3, blocks_y: 2, block_size_m: [28.0, 38.0]}
    route: [[0, 0], [0, 1], [1, 1], [2, 1], [2, 0], [1, 0]]
  "42":
    scene: garden
    seed: 6042
    frames: route
    scene_overrides: {block_size_m: [25.0, 35.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]]
  "43":
    scene: corridor
    seed: 6043
    frames: route
    scene_overrides: {block_size_m: [20.0, 30.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]]
  "44":
    scene: urban
    seed: 6044
    frames: route
    scene_overrides: {blocks_x: 3, blocks_y: 3, block_size_m: [30.0, 42.0]}
    route: [[1, 0], [1, 1], [0, 1], [0, 2], [1, 2]]
  "45":
    scene: urban
    seed: 6045
    frames: route
    scene_overrides: {blocks_x: 4, blocks_y: 3, block_size_m: [35.0, 50.0]}
    route: [[0, 0], [2, 0], [2, 1], [0, 1], [0, 2], [1, 2]]
  "46":
    scene: garden
    seed: 6046
    frames: route
    scene_overrides: {block_size_m: [22.0, 32.0]}
    route: [[0, 1], [1, 1], [1, 0], [0, 0], [0, 1]]
  "47":
    scene: corridor
    seed: 6047
    frames: route
    scene_overrides: {block_size_m: [18.0, 28.0]}
    route: [[0, 1], [1, 1], [1, 0], [0, 0], [0, 1]]
  "48":
    scene: urban
    seed: 6048
    frames: route
    scene_overrides: {blocks_x: 3, blocks_y: 3, block_size_m: [30.0, 40.0]}
    route: [[2, 2], [1, 2], [1, 1], [0, 1], [0, 0], [1, 0]]
  "49":
    scene: corridor
    seed: 6049
    frames: route
    scene_overrides: {block_size_m: [20.0, 30.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]]
