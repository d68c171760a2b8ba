# A few very small sequences for the tests (seconds): small worlds, 4 frames, 64 x 128 rays.
name: tiny
root: datasets/synthetic_tiny
sequences:
  "95":
    scene: urban
    seed: 95
    frames: 4
    scene_overrides: {blocks_x: 1, blocks_y: 1, block_size_m: [30.0, 35.0]}
    sensor_overrides: {columns: 128}
  "96":
    scene: garden
    seed: 96
    frames: 4
    scene_overrides: {blocks_x: 1, blocks_y: 1, block_size_m: [25.0, 30.0]}
    sensor_overrides: {columns: 128}
  "97":
    scene: corridor
    seed: 97
    frames: 4
    scene_overrides: {blocks_x: 1, blocks_y: 1, block_size_m: [20.0, 25.0]}
    sensor_overrides: {columns: 128}
