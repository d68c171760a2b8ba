# KITTI-like streets: blocks of buildings with glass shop fronts, parked cars, poles, trees.
_target_: dlc.sim.worlds.build_urban
name: urban
blocks_x: 4               # drivable blocks (plus one ring of blocks outside the grid)
blocks_y: 3
block_size_m: [55.0, 85.0]
street_width_m: 14.0
sidewalk_m: 3.0
building_height_m: [8.0, 25.0]
lot_width_m: [10.0, 25.0]
shop_glass_prob: 0.45     # per street-facing facade: glass shop front on the ground floor
curtain_glass_prob: 0.08  # per street-facing facade: all-glass facade
car_prob: 0.55            # per parking slot (cars have glass cabins)
pole_spacing_m: 25.0
tree_spacing_m: 14.0
drive:                    # trajectory limits (dlc.sim.trajectory.DRIVE_DEFAULTS)
  speed_mps: 9.0
  speed_jitter: 0.12
  lane_offset_m: 1.8      # drive right of the centre line
  turn_radius_m: 9.0
  max_yaw_rate_dps: 35.0
  max_lat_acc_mps2: 2.5
  max_long_acc_mps2: 1.2
  sensor_height_m: 1.73
