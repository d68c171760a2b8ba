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
# simulator only
rosette_hz: [73.1, -49.7]   # rotation rates of the two prisms (incommensurate: never repeats)
range_sigma_m: 0.02
intensity_sigma: 0.02
