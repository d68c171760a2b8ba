# Training-side sequences for a denoiser that transfers to real recordings (the real-data checks of scripts/bench_real.py):
# five sensors at 10 Hz with motion distortion (a real spinning LiDAR's conditions), falling
# snow and rain of several rates, particle ranges and reflectances (the ``weather`` noise model,
# dlc/sim/noise.py), and clear sequences whose glass / mixed-pixel / outlier rates are a
# fraction of the default ones (real recordings such as KITTI hold far fewer ghosts than the
# default noise config). Pooled with the other training suites by D-Net's data=transfer.
# Seeds 7000 + id, used by no other suite; ids 72-78 and 83-94 collide with no other suite.
#   python scripts/make_synthetic.py suite=weather       (~3,800 frames, about two minutes)
#   training 83-92 (two per sensor: snow or rain, and clear), 72-77 (heavy snowfall, one per
#   sensor, the VLP-32C also at 1200 columns); validation 93 (vlp32c, snow), 94 (hdl64,
#   clear), 78 (ouster64, heavy snow)
# The weather figures are spread over the range the model covers (rate 0.03-0.45 of the rays
# that meet a surface, range scale 3-10 m, reflectance up to 0.02-0.06), not fitted to any
# recording.
name: weather
root: datasets/synthetic_weather
sequences:
  "83":
    scene: urban
    sensor: vlp16
    seed: 7083
    frames: 200
    gps: {enabled: false}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [30.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0]]
    noise:
      weather: {rate: 0.15, range_scale_m: 5.0, intensity: [0.0, 0.04]}
  "84":
    scene: garden
    sensor: vlp16
    seed: 7084
    frames: 200
    gps: {enabled: false}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [24.0, 32.0]}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1]]
    noise:
      weather: {rate: 0.03, range_scale_m: 3.0, intensity: [0.0, 0.02]}
  "85":
    scene: urban
    sensor: vlp32c
    seed: 7085
    frames: 200
    gps: {enabled: false}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [30.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0]]
    noise:
      weather: {rate: 0.08, range_scale_m: 6.0, intensity: [0.0, 0.04]}
  "86":
    scene: garden
    sensor: vlp32c
    seed: 7086
    frames: 200
    gps: {enabled: false}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [24.0, 32.0]}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1]]
    noise:
      weather: {rate: 0.2, range_scale_m: 8.0, intensity: [0.0, 0.06]}
  "87":
    scene: urban
    sensor: hdl64
    seed: 7087
    frames: 200
    gps: {enabled: false}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [30.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0]]
    noise:
      weather: {rate: 0.04, range_scale_m: 8.0, intensity: [0.0, 0.04]}
      mixed: {prob: 0.1}
      outlier: {prob: 0.001}
      glass: {reflect_normal: 0.03, reflect_grazing: 0.25, transmit: 0.2}
  "88":
    scene: garden
    sensor: hdl64
    seed: 7088
    frames: 200
    gps: {enabled: false}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [24.0, 32.0]}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1]]
    noise:
      mixed: {prob: 0.1}
      outlier: {prob: 0.001}
      glass: {reflect_normal: 0.03, reflect_grazing: 0.25, transmit: 0.2}
  "89":
    scene: urban
    sensor: ouster64
    seed: 7089
    frames: 200
    gps: {enabled: false}
    sensor_overrides: {columns: 512}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [30.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0]]
    noise:
      weather: {rate: 0.1, range_scale_m: 4.0, intensity: [0.0, 0.03]}
  "90":
    scene: corridor
    sensor: ouster64
    seed: 7090
    frames: 200
    gps: {enabled: false}
    sensor_overrides: {columns: 512}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [20.0, 28.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0]]
    noise:
      mixed: {prob: 0.1}
      outlier: {prob: 0.001}
      glass: {reflect_normal: 0.03, reflect_grazing: 0.25, transmit: 0.2}
  "91":
    scene: urban
    sensor: livox_avia
    seed: 7091
    frames: 200
    gps: {enabled: false}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [30.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0]]
    noise:
      weather: {rate: 0.06, range_scale_m: 10.0, intensity: [0.0, 0.05]}
  "92":
    scene: garden
    sensor: livox_avia
    seed: 7092
    frames: 200
    gps: {enabled: false}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [24.0, 32.0]}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1]]
  "93":
    scene: urban
    sensor: vlp32c
    seed: 7093
    frames: 200
    gps: {enabled: false}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [30.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0]]
    noise:
      weather: {rate: 0.1, range_scale_m: 6.0, intensity: [0.0, 0.04]}
  "94":
    scene: urban
    sensor: hdl64
    seed: 7094
    frames: 200
    gps: {enabled: false}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [30.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0]]
    noise:
      mixed: {prob: 0.1}
      outlier: {prob: 0.001}
      glass: {reflect_normal: 0.03, reflect_grazing: 0.25, transmit: 0.2}
  "72":
    scene: urban
    sensor: vlp32c
    seed: 7072
    frames: 200
    gps: {enabled: false}
    sensor_overrides: {columns: 1200}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [30.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0]]
    noise:
      weather: {rate: 0.35, range_scale_m: 5.0, intensity: [0.0, 0.03]}
  "73":
    scene: garden
    sensor: vlp32c
    seed: 7073
    frames: 200
    gps: {enabled: false}
    sensor_overrides: {columns: 1200}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [24.0, 32.0]}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1]]
    noise:
      weather: {rate: 0.45, range_scale_m: 7.0, intensity: [0.0, 0.03]}
  "74":
    scene: urban
    sensor: hdl64
    seed: 7074
    frames: 200
    gps: {enabled: false}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [30.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0]]
    noise:
      weather: {rate: 0.3, range_scale_m: 6.0, intensity: [0.0, 0.04]}
  "75":
    scene: garden
    sensor: vlp16
    seed: 7075
    frames: 200
    gps: {enabled: false}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [24.0, 32.0]}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1]]
    noise:
      weather: {rate: 0.4, range_scale_m: 5.0, intensity: [0.0, 0.04]}
  "76":
    scene: urban
    sensor: ouster64
    seed: 7076
    frames: 200
    gps: {enabled: false}
    sensor_overrides: {columns: 512}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [30.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0]]
    noise:
      weather: {rate: 0.3, range_scale_m: 8.0, intensity: [0.0, 0.03]}
  "77":
    scene: urban
    sensor: livox_avia
    seed: 7077
    frames: 200
    gps: {enabled: false}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [30.0, 40.0]}
    route: [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0]]
    noise:
      weather: {rate: 0.3, range_scale_m: 6.0, intensity: [0.0, 0.04]}
  "78":
    scene: garden
    sensor: ouster64
    seed: 7078
    frames: 200
    gps: {enabled: false}
    sensor_overrides: {columns: 512}
    scene_overrides: {blocks_x: 2, blocks_y: 2, block_size_m: [24.0, 32.0]}
    route: [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0], [0, 1]]
    noise:
      weather: {rate: 0.35, range_scale_m: 6.0, intensity: [0.0, 0.03]}
