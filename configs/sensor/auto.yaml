# sensor=auto: the range-image projection (beams, vertical field of view) is inferred from the
# first keyframe's elevation angles (dlc.loop.range_image.RangeProjection.infer). Loop closure
# and evaluation only; the simulator needs a real sensor.
name: auto
auto: true
max_range_m: 100.0
