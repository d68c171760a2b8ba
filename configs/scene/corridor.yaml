# The paper's case 2: narrow passages between buildings with long glass walls and pillars.
# Paper extent ~350 m x 400 m: blocks_x=6, blocks_y=7 with block_size_m [45, 55] (suite=paper).
_target_: dlc.sim.worlds.build_corridor
name: corridor
blocks_x: 3
blocks_y: 3
block_size_m: [30.0, 50.0]
street_width_m: 7.0       # passage width
building_height_m: [12.0, 30.0]
glass_wall_prob: 0.65     # per facade: long glass curtain wall
mullion_every_m: 3.0
pillar_prob: 0.6          # per glass facade: a colonnade in front of it
pillar_spacing_m: 6.0
pillar_offset_m: 1.2
drive:
  speed_mps: 3.5
  speed_jitter: 0.1
  lane_offset_m: 0.0
  turn_radius_m: 2.5
  max_yaw_rate_dps: 45.0
  max_lat_acc_mps2: 2.0
  max_long_acc_mps2: 0.8
  sensor_height_m: 1.2
