# python scripts/bench_real.py [checkpoints=[checkpoints/denoise_net.pt,outputs/dn/X/best.ckpt]]
# The real-data checks of the denoisers (dlc.eval.real_checks): D-Net and SOR / ROR / DROR on
# real KITTI local maps (fraction removed) and on a real labelled snow scan (WADS: precision /
# recall / F1 of the removed points against 110 falling snow, real points kept), and the full
# system on a real narrow-field recording run with the defaults (odometry ATE, revisits linked,
# false loops). Prints the tables and writes results.json + results.md under out_dir. Data
# absent under shared= are skipped with a message.
shared: ../shared/data     # holds kitti00_first16/, wads_sample/, real_livox_hku2/ (its README.md)
checkpoints: [checkpoints/denoise_net.pt]   # one D-Net row set per checkpoint, side by side
classical: [sor, ror, dror]                 # options of configs/denoiser (shipped defaults)
pipeline: full             # whose keyframe rule and local-map voxel cut the KITTI maps
kitti:
  folder: kitti00_first16  # KITTI layout with poses/XX.txt (real HDL-64E)
  sequence: "00"
  frames: null             # its first N scans only (null: all 16)
  scan_correction: kitti_hdl64   # what scan_correction=auto applies to real KITTI scans
  scan_voxel_m: 0.2        # single scans, at the pipeline's local-map voxel
  intensity_scale: auto    # the intensity contract (dlc.io.intensity); KITTI is 0-1 already
wads:
  folder: wads_sample      # labelled scan(s): scan.bin + scan.label (SemanticKITTI classes)
  label_map: wads          # configs/label_map: 110 falling snow = noise, all else real
  intensity: [auto, raw]   # auto: as a user reads them (0-255 -> /255); raw: the file's 0-255
  voxels_m: [0, 0.2]       # 0: the scan as recorded; 0.2: the pipeline's local-map voxel
  # Validation rows (the targets do not read them): the targets' scans changed as another
  # sensor or driver would give them (dlc.eval.real_checks.augment_cloud)
  augment:
    - {name: "intensity x0.3", gain: 0.3}      # a driver's darker scale
    - {name: "intensity x3", gain: 3.0}        # a brighter one (clipped to 1)
    - {name: "thinned to 50 %", keep: 0.5}     # a sparser sensor
    - {name: "range noise 3 cm", range_sigma_m: 0.03}
  augment_seed: 0
narrow:                    # a real narrow-field recording, run as a user runs it (run_slam)
  enabled: true
  folder: real_livox_hku2  # scans/*.pcd, poses.txt (KITTI rows, LiDAR frame), times.txt
  scans: scans
  poses: poses.txt
  times: times.txt
  overrides: [pipeline=full, denoiser=dnet, loop=lcnet]   # the full system; all else default
  progress: true
targets:                   # the real-data checks: D-Net on real KITTI maps and the WADS snow scan
  kitti_max_removed: 0.05
  wads_min_f1: 0.70
  wads_min_real_kept: 0.95
  wads_intensity: auto     # the WADS row the targets read
  wads_voxel_m: 0
  narrow_max_ate_m: 0.20   # the narrow-field recording: odometry ATE (metres)
  narrow_min_linked: 0.5   # share of its revisits linked by an accepted loop (and no false one)
threads: 2                 # torch threads (and OMP_NUM_THREADS unless set)
out_dir: outputs/bench_real/${now:%Y-%m-%d}/${now:%H-%M-%S}

defaults:
  - _self_
  - override hydra/job_logging: stdout   # no .log file in the working directory

hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
