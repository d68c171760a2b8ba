# A second test set for the per-sensor loop-closure checks of scripts/bench_sensors.py, on another block
# layout and route than suite=sensors_test: 3 x 2 blocks, the loop driven along x first. Made
# after the checks passed on 50-52, to see whether they hold on a layout nothing was chosen on;
# nothing is trained or calibrated on it. Seeds 9100 + k, used by no other suite; ids 53-55
# collide with no other.
#   python scripts/make_synthetic.py suite=sensors_check                 (~30 s, ~1.3 GB)
#   python scripts/bench_sensors.py root=datasets/synthetic_sensors_check 'sequences=[53,54,55]'
#   53 vlp16, 54 ouster64 (its 512 x 10 mode), 55 livox_avia
name: sensors_check
root: datasets/synthetic_sensors_check
sequences:
  "53":
    scene: urban
    sensor: vlp16
    seed: 9100
    frames: route
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 3, blocks_y: 2, block_size_m: [32.0, 44.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [2, 0], [2, 1], [1, 1], [1, 0], [0, 0]]
  "54":
    scene: urban
    sensor: ouster64
    seed: 9101
    frames: route
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0, columns: 512}
    scene_overrides: {blocks_x: 3, blocks_y: 2, block_size_m: [32.0, 44.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [2, 0], [2, 1], [1, 1], [1, 0], [0, 0]]
  "55":
    scene: urban
    sensor: livox_avia
    seed: 9102
    frames: route
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 3, blocks_y: 2, block_size_m: [32.0, 44.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [2, 0], [2, 1], [1, 1], [1, 0], [0, 0]]
