# LC-Net with the range-image encoder (CPU default). dlc.models.lc_net.LCNetConfig.
_target_: dlc.models.lc_net.LCNetConfig
encoder: range
rows: 16                  # network range image; vertical FOV from the sensor config
cols: 180                 # <= half the azimuth samples of the sensors it sees (sim: 320)
channels: [range, height, intensity, mask]
widths: [16, 32, 64, 64]
width_downsample: 1       # 180 columns -> 90 yaw bins of 4 deg
num_points: 2048
point_columns: 90
knn: 16
descriptor_dim: 128
max_range: 80.0
pixel_return: closest     # closest | supported: the nearest return per pixel that lies on a
                          # surface (dlc.loop.range_image.RangeProjection); the shipped
                          # lc_net.pt was trained with closest and is used with supported
