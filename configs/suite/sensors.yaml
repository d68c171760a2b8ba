# Training-side synthetic sequences from five sensors: the data on which
# D-Net and LC-Net learn to be sensor-agnostic, and per-sensor validation sequences on which
# loop thresholds are calibrated (never on test sequences).
#   python scripts/make_synthetic.py suite=sensors      (only=[20,21]: a subset)
# ~10,100 frames, ~8.4 GB; ~0.02-0.08 s per frame on 2 cores (5-10 min for the suite).
# Like synthetic_loop 10-19 (checkpoints/README.md): 5 Hz, no motion distortion, no GPS, routes
# with revisits; seed = 4000 + id, used by no other suite (test sequences of these sensors
# should take 5000+). Ids 20-39, 58, 62-69 and 79 collide with no other suite (test 00-08/60/70,
# training 10-19, pipeline 40-49, demo 80-82, tiny 95-97, paper 61/71).
#   training 20-34: per sensor urban, garden, corridor (3 ids each, sensors in the order
#     below), 275 frames (55 s): one small-block loop (closes after ~31 s, so its end is a
#     same-direction revisit), the first street again, a U-turn and that street backwards
#     (an opposite-direction revisit); R1 counter-clockwise, R2 clockwise, alternating.
#   validation 35-39 (and 58, a second Livox Avia one): one urban sequence per sensor, as
#     long as its route (~380-410 frames): a loop, then a second block and back through the
#     first (same- and opposite-direction revisits), like sequence 19.
# Sizes per frame (velodyne + labels + timestamps + clean): vlp16 16 x 1800 rays, vlp32c 32 x
# 600, hdl64 64 x 320, ouster64 64 x 512 (its 512 x 10 mode; 1024 doubles the data), livox_avia
# 6 x 4000.
#   sensors: vlp16 20-22 / 35, vlp32c 23-25 / 36, hdl64 26-28 / 37, ouster64 29-31 / 38,
#            livox_avia 32-34 / 39, and 62-69, 79 (more Livox training, as long as their routes:
#            LC-Net's trailing context needs opposite-direction revisits to learn from)
name: sensors
root: datasets/synthetic_sensors
sequences:
  # vlp16: training
  "20":
    scene: urban
    sensor: vlp16
    seed: 4020
    frames: 275
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [32.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [0, 0], [0, 1]]
  "21":
    scene: garden
    sensor: vlp16
    seed: 4021
    frames: 275
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [23.0, 29.0]}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1], [0, 0], [1, 0]]
  "22":
    scene: corridor
    sensor: vlp16
    seed: 4022
    frames: 275
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [13.0, 18.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [0, 0], [0, 1]]
  # vlp32c: training
  "23":
    scene: urban
    sensor: vlp32c
    seed: 4023
    frames: 275
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [32.0, 40.0]}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1], [0, 0], [1, 0]]
  "24":
    scene: garden
    sensor: vlp32c
    seed: 4024
    frames: 275
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [23.0, 29.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [0, 0], [0, 1]]
  "25":
    scene: corridor
    sensor: vlp32c
    seed: 4025
    frames: 275
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [13.0, 18.0]}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1], [0, 0], [1, 0]]
  # hdl64: training
  "26":
    scene: urban
    sensor: hdl64
    seed: 4026
    frames: 275
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [32.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [0, 0], [0, 1]]
  "27":
    scene: garden
    sensor: hdl64
    seed: 4027
    frames: 275
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [23.0, 29.0]}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1], [0, 0], [1, 0]]
  "28":
    scene: corridor
    sensor: hdl64
    seed: 4028
    frames: 275
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [13.0, 18.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [0, 0], [0, 1]]
  # ouster64: training
  "29":
    scene: urban
    sensor: ouster64
    seed: 4029
    frames: 275
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0, columns: 512}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [32.0, 40.0]}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1], [0, 0], [1, 0]]
  "30":
    scene: garden
    sensor: ouster64
    seed: 4030
    frames: 275
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0, columns: 512}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [23.0, 29.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [0, 0], [0, 1]]
  "31":
    scene: corridor
    sensor: ouster64
    seed: 4031
    frames: 275
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0, columns: 512}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [13.0, 18.0]}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1], [0, 0], [1, 0]]
  # livox_avia: training
  "32":
    scene: urban
    sensor: livox_avia
    seed: 4032
    frames: 275
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [32.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [0, 0], [0, 1]]
  "33":
    scene: garden
    sensor: livox_avia
    seed: 4033
    frames: 275
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [23.0, 29.0]}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1], [0, 0], [1, 0]]
  "34":
    scene: corridor
    sensor: livox_avia
    seed: 4034
    frames: 275
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [13.0, 18.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [0, 0], [0, 1]]
  # validation (loop thresholds per sensor)
  "35":
    scene: urban
    sensor: vlp16
    seed: 4035
    frames: route
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 3, blocks_y: 2, block_size_m: [32.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [2, 0], [2, 1], [1, 1], [1, 0], [0, 0]]
  "36":
    scene: urban
    sensor: vlp32c
    seed: 4036
    frames: route
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 3, blocks_y: 2, block_size_m: [32.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [2, 0], [2, 1], [1, 1], [1, 0], [0, 0]]
  "37":
    scene: urban
    sensor: hdl64
    seed: 4037
    frames: route
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 3, blocks_y: 2, block_size_m: [32.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [2, 0], [2, 1], [1, 1], [1, 0], [0, 0]]
  "38":
    scene: urban
    sensor: ouster64
    seed: 4038
    frames: route
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0, columns: 512}
    scene_overrides: {blocks_x: 3, blocks_y: 2, block_size_m: [32.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [2, 0], [2, 1], [1, 1], [1, 0], [0, 0]]
  "39":
    scene: urban
    sensor: livox_avia
    seed: 4039
    frames: route
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 3, blocks_y: 2, block_size_m: [32.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [2, 0], [2, 1], [1, 1], [1, 0], [0, 0]]
  # livox_avia: more training (LC-Net with trailing context learns opposite-direction revisits
  # of a 70 deg field of view from these; not in D-Net's data=sensors lists)
  "62":
    scene: urban
    sensor: livox_avia
    seed: 4062
    frames: route
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 3, blocks_y: 3, block_size_m: [30.0, 38.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [1, 1], [2, 1], [2, 2], [1, 2], [1, 1], [1, 0], [0, 0]]
  "63":
    scene: urban
    sensor: livox_avia
    seed: 4063
    frames: route
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [36.0, 44.0]}
    route: [[1, 1], [0, 1], [0, 0], [1, 0], [1, 1], [0, 1], [1, 1], [1, 0]]
  "64":
    scene: garden
    sensor: livox_avia
    seed: 4064
    frames: route
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 3, blocks_y: 2, block_size_m: [24.0, 30.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [2, 0], [2, 1], [1, 1], [1, 0], [0, 0]]
  "65":
    scene: corridor
    sensor: livox_avia
    seed: 4065
    frames: route
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 2, blocks_y: 3, block_size_m: [13.0, 18.0]}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1], [0, 2], [1, 2], [1, 1], [0, 1], [0, 0]]
  "66":
    scene: urban
    sensor: livox_avia
    seed: 4066
    frames: route
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 3, blocks_y: 2, block_size_m: [34.0, 42.0]}
    route: [[2, 0], [2, 1], [1, 1], [1, 0], [2, 0], [2, 1], [2, 2], [1, 2], [1, 1], [2, 1], [2, 0]]
  "67":
    scene: urban
    sensor: livox_avia
    seed: 4067
    frames: route
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 2, blocks_y: 3, block_size_m: [28.0, 36.0]}
    route: [[0, 2], [1, 2], [1, 1], [0, 1], [0, 2], [1, 2], [1, 3], [0, 3], [0, 2], [0, 1], [0, 0], [1, 0], [1, 1]]
  "68":
    scene: garden
    sensor: livox_avia
    seed: 4068
    frames: route
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [22.0, 28.0]}
    route: [[1, 1], [0, 1], [0, 0], [1, 0], [1, 1], [0, 1], [0, 2], [1, 2], [1, 1], [1, 0]]
  "69":
    scene: urban
    sensor: livox_avia
    seed: 4069
    frames: route
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 3, blocks_y: 3, block_size_m: [32.0, 40.0]}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1], [1, 1], [2, 1], [2, 0], [1, 0], [1, 1], [0, 1], [0, 0]]
  "79":
    scene: corridor
    sensor: livox_avia
    seed: 4079
    frames: route
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 3, blocks_y: 2, block_size_m: [14.0, 19.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [2, 0], [2, 1], [1, 1], [1, 0], [0, 0]]
  # livox_avia: a second validation sequence (its threshold is chosen on 39 and 58 pooled)
  "58":
    scene: urban
    sensor: livox_avia
    seed: 4058
    frames: route
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 2, blocks_y: 3, block_size_m: [34.0, 40.0]}
    route: [[1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [1, 1], [1, 2], [0, 2], [0, 1], [1, 1], [1, 0]]
