# The noisy-scene test sequences of scripts/bench_noise.py (10 Hz sweeps with motion distortion, as
# the sensors record them): falling snow and rain at several
# rates and glass-dense streets and corridors, on four sensors, each route a loop around a block,
# its first street again (same-direction revisits) and back down it after a U-turn
# (opposite-direction revisits). Nothing is trained, calibrated or chosen on them: choices are
# made on suite=noise_val. Seeds 8000 + id, used by no other suite; ids 110-117 collide with no
# other. 110 / 111 / 112 are one world and route (seed 8110) at snow rates 0 / 0.1 / 0.3 (the
# simulator draws weather after every other effect, so only the snow differs): the clear
# reference and the rate curve of bench_noise's plot.
#   python scripts/make_synthetic.py suite=noise_test      (~4,600 frames, about 6 min on 2 cores)
# Weather: rate = P(particle) per ray that meets a surface, range ~ the sensor's min_range + Exp(range_scale_m)
# (configs/noise/default.yaml); rain is denser near the sensor and darker than snow.
name: noise_test
root: datasets/synthetic_noise_test
sequences:
  "110":   # clear reference of 111 / 112
    scene: urban
    sensor: hdl64
    seed: 8110
    frames: route
    gps: {enabled: false}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [30.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [0, 0]]
  "111":   # light snow
    scene: urban
    sensor: hdl64
    seed: 8110
    frames: route
    gps: {enabled: false}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [30.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [0, 0]]
    noise:
      weather: {rate: 0.1, range_scale_m: 6.0, intensity: [0.0, 0.04]}
  "112":   # heavy snow
    scene: urban
    sensor: hdl64
    seed: 8110
    frames: route
    gps: {enabled: false}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [30.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [0, 0]]
    noise:
      weather: {rate: 0.3, range_scale_m: 6.0, intensity: [0.0, 0.04]}
  "113":   # moderate snow
    scene: urban
    sensor: vlp32c
    seed: 8113
    frames: route
    gps: {enabled: false}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [30.0, 40.0]}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1], [0, 0]]
    noise:
      weather: {rate: 0.2, range_scale_m: 8.0, intensity: [0.0, 0.04]}
  "114":   # rain
    scene: garden
    sensor: ouster64
    seed: 8114
    frames: route
    gps: {enabled: false}
    sensor_overrides: {columns: 512}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [25.0, 35.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [0, 0]]
    noise:
      weather: {rate: 0.25, range_scale_m: 3.0, intensity: [0.0, 0.02]}
  "115":   # heavy snow
    scene: urban
    sensor: vlp16
    seed: 8115
    frames: route
    gps: {enabled: false}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [30.0, 40.0]}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1], [0, 0]]
    noise:
      weather: {rate: 0.35, range_scale_m: 5.0, intensity: [0.0, 0.04]}
  "116":   # glass-dense street
    scene: urban
    sensor: hdl64
    seed: 8116
    frames: route
    gps: {enabled: false}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [30.0, 40.0], shop_glass_prob: 0.95, curtain_glass_prob: 0.8}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1], [0, 0]]
  "117":   # glass-dense corridor
    scene: corridor
    sensor: ouster64
    seed: 8117
    frames: route
    gps: {enabled: false}
    sensor_overrides: {columns: 512}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [20.0, 30.0], glass_wall_prob: 0.95}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [0, 0]]
