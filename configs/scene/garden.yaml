# The paper's case 1: lawns crossed by paths, trees, hedges and glass-faced buildings.
# Paper extent ~500 m x 500 m: blocks_x=blocks_y=5 with block_size_m [85, 100] (suite=paper).
_target_: dlc.sim.worlds.build_garden
name: garden
blocks_x: 3
blocks_y: 3
block_size_m: [55.0, 80.0]
street_width_m: 5.0       # paths
hedge_height_m: [1.1, 2.0]
hedge_prob: 0.7
trees_per_ha: 60.0
building_prob: 0.6        # per lawn: one glass-faced building
building_size_m: [14.0, 35.0]
building_height_m: [6.0, 16.0]
glass_prob: 0.8           # per facade: curtain wall (else shop front)
pole_spacing_m: 30.0
drive:
  speed_mps: 5.0
  speed_jitter: 0.1
  lane_offset_m: 0.8
  turn_radius_m: 4.0
  max_yaw_rate_dps: 40.0
  max_lat_acc_mps2: 2.0
  max_long_acc_mps2: 1.0
  sensor_height_m: 1.2
