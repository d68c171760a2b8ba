# The paper's extents: garden ~500 m x 500 m (case 1) and corridor ~350 m x 400 m (case 2),
# each driven around its perimeter (same-direction revisit), then through the middle and back
# after a U-turn (opposite-direction revisits). Large: ~6800 + ~7400 frames (~12 GB, roughly
# 10-15 min on 2 cores). For users with time and disk.
name: paper
root: datasets/synthetic_paper
sequences:
  "61":
    scene: garden
    seed: 61
    frames: route
    scene_overrides: {blocks_x: 5, blocks_y: 5, block_size_m: [88.0, 100.0]}
    route: [[0, 0], [5, 0], [5, 5], [0, 5], [0, 0], [3, 0], [3, 5], [3, 0]]
  "71":
    scene: corridor
    seed: 71
    frames: route
    scene_overrides: {blocks_x: 6, blocks_y: 7, block_size_m: [44.0, 56.0]}
    route: [[0, 0], [6, 0], [6, 7], [0, 7], [0, 0], [3, 0], [3, 7], [3, 0]]
