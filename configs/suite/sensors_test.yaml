# Test-side sequences of the sensors the simulator's HDL-64 is not: the
# per-sensor loop-closure checks of scripts/bench_sensors.py run here, and nothing is ever
# trained or calibrated on them (thresholds come from the validation sequences 35-39 of
# suite=sensors). Seeds 5000 + id, used by no other suite; ids 50-52 collide with no other.
#   python scripts/make_synthetic.py suite=sensors_test      (~1,300 frames, ~2 min, ~1.4 GB)
# Like the validation sequences (5 Hz, no motion distortion, no GPS) but on another block
# layout and route: a loop, the first street again, then a second block and back through the
# first (same- and opposite-direction revisits).
#   50 vlp16, 51 ouster64 (its 512 x 10 mode), 52 livox_avia
name: sensors_test
root: datasets/synthetic_sensors_test
sequences:
  "50":
    scene: urban
    sensor: vlp16
    seed: 5050
    frames: route
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 2, blocks_y: 3, block_size_m: [30.0, 42.0]}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1], [0, 2], [1, 2], [1, 1], [0, 1], [0, 0]]
  "51":
    scene: urban
    sensor: ouster64
    seed: 5051
    frames: route
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0, columns: 512}
    scene_overrides: {blocks_x: 2, blocks_y: 3, block_size_m: [30.0, 42.0]}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1], [0, 2], [1, 2], [1, 1], [0, 1], [0, 0]]
  "52":
    scene: urban
    sensor: livox_avia
    seed: 5052
    frames: route
    motion_distortion: false
    gps: {enabled: false}
    sensor_overrides: {rate_hz: 5.0}
    scene_overrides: {blocks_x: 2, blocks_y: 3, block_size_m: [30.0, 42.0]}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1], [0, 2], [1, 2], [1, 1], [0, 1], [0, 0]]
