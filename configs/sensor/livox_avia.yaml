# Livox Avia: non-repetitive rosette, 70.4 deg (horizontal) x 77.2 deg (vertical), forward (+x).
name: livox_avia
type: rosette
rows: 6                 # laser beams
beams: ${.rows}
fov_up_deg: 38.6
fov_down_deg: -38.6
fov_h_deg: 70.4
columns: 4000           # samples per beam per sweep (6 x 4000 = 24k points per 0.1 s, 240 kHz)
min_range_m: 1.0
max_range_m: 200.0
rate_hz: 10.0
# Intensity: readers divide the raw values by this scale into [0, 1] (dlc.io.intensity). auto
# infers it from the first readable scan (max <= 1: 1, <= 255: 255, else 65535) and logs it; a
# number fixes it. The Livox driver publishes 0-255 reflectivity: a real recording whose first
# scans may all be dark reads right with sensor.intensity_scale=255. dlc's simulator writes 0-1
# for every sensor, whatever this says (dataset=synthetic reads it with 1).
intensity_scale: auto
# Odometry defaults for this sensor: configs/odometry/kiss_icp.yaml takes sensor.odometry.*
# over KISS-ICP's own (which the other sensors keep). KISS-ICP's 100 m range gives 1 m map
# voxels (max_range / 100), too coarse for the few returns of this sparse 70 deg field of view.
# Chosen on the simulated Livox sequences of suite=sensors (32 urban, 33 garden, 34 corridor,
# 39 urban; pipeline=odometry), ATE [m] / drift [%] at max_range_m 40 / 60 / 80 / 100:
#   32: 4.64 / 0.82 / 0.32 / 0.46 m      33: 0.60 / 0.73 / 0.23 / 0.24 m
#   34: 3.10 / 4.40 / 7.19 / 11.63 m     39: 6.21 / 0.95 / 0.81 / 0.23 m
#   mean drift 3.2 / 1.9 / 3.0 / 6.5 %: 60 m is the only range that never fails badly (80-100 m
#   lose the corridor, 40 m the streets). On a real Livox Avia recording (KITTI layout, outside this repo) the ATE was
#   1.54 m at 100 m and 0.15 m at 60 m; the KITTI HDL-64E scan correction is never applied to
#   it (3.39 m).
odometry:
  max_range_m: 60.0
# simulator only
rosette_hz: [73.1, -49.7]   # rotation rates of the two prisms (incommensurate: never repeats)
range_sigma_m: 0.02
intensity_sigma: 0.02
# Loop verification: the defaults (0.7 / 0.8 of configs/verification), no tighter block here.
# The 0.92 / 0.94 this sensor had were chosen on simulated sequence 39 alone and refused every
# true candidate of a real Livox-type recording (fitness 0.79-0.87). Chosen again on the
# validation sequences 39 and 58 with the shared real folder, candidates of pipeline=full runs
# as the loop closer now verifies them (3.8 m cap, two starts, the ambiguity check): 0.7 / 0.8
# accept 41 of the 47 true ones and no false one (the best false: fitness 0.60 / structure
# 0.33), 0.92 / 0.94 accept 35 and none of the real ones; the tightest choice that keeps every
# accepted true one is looser than the defaults, and a sensor's thresholds only tighten them.
