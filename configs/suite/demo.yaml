# One short sequence per scene, each with >= 1 same-direction and >= 1 opposite-direction revisit
# (within 5 m, > 30 s apart): a loop around a block, part of it again, then a U-turn back.
# 98 is 80 in heavy falling snow: the same scene, seed and route, so the same world and drive
# (the simulator draws weather after every other effect: only the snow differs), to show what
# denoising does. Weather: dlc/sim/noise.py, item 4 (as configs/suite/noise_test.yaml's 112).
name: demo
root: datasets/synthetic
sequences:
  "80":
    scene: urban
    seed: 80
    frames: route
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [30.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [0, 0]]
  "81":
    scene: garden
    seed: 81
    frames: route
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [25.0, 35.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [0, 0]]
  "82":
    scene: corridor
    seed: 82
    frames: route
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [20.0, 30.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [0, 0]]
  "98":   # 80 in heavy snow
    scene: urban
    seed: 80
    frames: route
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [30.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [0, 0]]
    noise:
      weather: {rate: 0.3, range_scale_m: 6.0, intensity: [0.0, 0.04]}
