# pipeline=full: odometry -> keyframe -> denoiser= -> loop= detector -> verification= -> backend=.
# The keyframe work runs on a background worker so it does not stall the per-scan path.
name: full
keyframes:
  distance_m: 2.0
  rotation_deg: 15.0
  local_map: true        # Denoise-Net and the loop detector consume keyframe local maps
  voxel_size_m: 0.2
stages:
  - _target_: dlc.slam.keyframe_slam.KeyframeSlam
    out_dir: ${out_dir}
    denoiser: ${denoiser}
    backend: ${backend}
    loop_closer:
      _target_: dlc.slam.loop_closer.LoopCloser
      detector: ${loop}        # a factory (_partial_): built per run with the sequence's sensor
      verifier: ${verification}
      sensor: ${sensor}
      sensor_from_meta: true   # the sensor of a simulator sequence's meta.yaml, else sensor=
      min_score: null          # verify every candidate the detector returns
      candidate_neighbors: 2   # keyframes on each side merged into the candidate's map
      drift_floor_m: 5.0       # reject candidates farther (current estimate) than floor + ratio x path
      drift_ratio: 0.1         # between them: odometry cannot have drifted that much (null: off)
      search_within_gate: true # LC-Net ranks only the keyframes the drift gate lets through
      odometry_guess: true     # verification also starts from the estimated relative pose
      join_nearest: true       # the loop joins the neighbourhood keyframe the query registers nearest
    odometry_sigma_per_m: [0.001, 0.01]    # rad, m added per metre of the step to backend.odometry_sigmas
    gps: false               # GPS factors from the sequence's gps.txt (t x y z, world frame)
    gps_max_dt_s: 0.05       # a GPS sample is tied to the frame nearest in time, within this
    max_backlog: null        # worker budget: skip denoising while more keyframes wait (null: never)
    asynchronous: true
    map_voxel_m: 0.2         # map.ply voxel size (null: no map.ply)
    save_keyframe_points: false   # keyframes/NNNNNN_{kept,removed}.npy per denoised keyframe (view_run.py)
    # a loop's denoised query registers against the candidates' maps before the denoiser
    # (unfiltered; chosen on validation 19 / 100 / 104, docs/benchmarks.md) or after it (denoised)
    verification_target: unfiltered
