# python scripts/make_synthetic.py scene=urban sensor=hdl64 frames=120 seed=7 sequence=90 root=datasets/synth90
# python scripts/make_synthetic.py suite=demo        (suite=default|demo|tiny|paper)
defaults:
  - scene: urban
  - sensor: hdl64
  - noise: default
  - suite: null
  - _self_

frames: 200               # sweeps at sensor.rate_hz (10 Hz)
seed: 0
sequence: "90"
root: ${oc.select:suite.root,datasets/synthetic}   # default: the suite's root
overwrite: false          # regenerate sequences that are already complete
only: null                # with a suite: list of sequence names to generate
route: null               # street-grid nodes [[i, j], ...]; null = seeded random walk
motion_distortion: true   # each ray cast from the pose at its own time, points expressed in
                          # the frame of the pose at the frame time (scan start), like KITTI
imu:                      # written to imu.txt (LiDAR frame), noise densities per sqrt(Hz)
  rate_hz: 100.0
  gyro_noise: 1.7e-4      # rad/s/sqrt(Hz)
  accel_noise: 2.0e-3     # m/s^2/sqrt(Hz)
  gyro_bias: 2.0e-3       # rad/s, initial bias sigma
  accel_bias: 0.03        # m/s^2
  gyro_bias_walk: 2.0e-5  # rad/s/sqrt(s)
  accel_bias_walk: 3.0e-3 # m/s^2/sqrt(s)
gps:                      # gps.txt: t x y z (world frame of the poses)
  enabled: true
  rate_hz: 1.0
  sigma_xy_m: 0.5
  sigma_z_m: 1.0
threads: 2                # Embree threads
progress: true
out_dir: outputs/make_synthetic/${now:%Y-%m-%d}/${now:%H-%M-%S}

hydra:
  run:
    dir: ${out_dir}
  job:
    chdir: false
