# Validation sequences for the noisy-scene benchmark (scripts/bench_noise.py): where the
# settings it reports with are chosen (the operating point of the denoisers on the loop path,
# LC-Net's noise training); never scored as a result. Like suite=noise_test (same route shapes,
# noise types and sensors), on other seeds and rates. Seeds 8000 + id; ids 100-105 collide with
# no other suite.
#   python scripts/make_synthetic.py suite=noise_val
name: noise_val
root: datasets/synthetic_noise_val
sequences:
  "100":   # snow
    scene: urban
    sensor: hdl64
    seed: 8100
    frames: route
    gps: {enabled: false}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [30.0, 40.0]}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1], [0, 0]]
    noise:
      weather: {rate: 0.2, range_scale_m: 6.0, intensity: [0.0, 0.04]}
  "101":   # heavy snow
    scene: urban
    sensor: vlp32c
    seed: 8101
    frames: route
    gps: {enabled: false}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [30.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [0, 0]]
    noise:
      weather: {rate: 0.3, range_scale_m: 6.0, intensity: [0.0, 0.04]}
  "102":   # rain
    scene: garden
    sensor: ouster64
    seed: 8102
    frames: route
    gps: {enabled: false}
    sensor_overrides: {columns: 512}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [25.0, 35.0]}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1], [0, 0]]
    noise:
      weather: {rate: 0.2, range_scale_m: 3.0, intensity: [0.0, 0.02]}
  "103":   # glass-dense street
    scene: urban
    sensor: ouster64
    seed: 8103
    frames: route
    gps: {enabled: false}
    sensor_overrides: {columns: 512}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [30.0, 40.0], shop_glass_prob: 0.95, curtain_glass_prob: 0.8}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [0, 0]]
  "104":   # glass-dense corridor
    scene: corridor
    sensor: hdl64
    seed: 8104
    frames: route
    gps: {enabled: false}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [20.0, 30.0], glass_wall_prob: 0.95}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1], [0, 0]]
  "105":   # heavy snow on a 16-beam sensor: the sparsest single scans the loop path cleans
    scene: urban
    sensor: vlp16
    seed: 8105
    frames: route
    gps: {enabled: false}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [30.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [0, 0]]
    noise:
      weather: {rate: 0.3, range_scale_m: 6.0, intensity: [0.0, 0.04]}
