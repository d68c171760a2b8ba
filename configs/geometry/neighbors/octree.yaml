# Neighbour search backend (dlc.geometry.neighbors.build). octree = native C++ octree
# (native/octree, Behley et al. 2015 shortcuts), exact uniform sampling within the ball.
backend: octree
bucket_size: 16   # most points in a leaf octant
min_extent: 0.0   # metres; octants this small are not split further
workers: -1       # query threads (std::thread), -1 = all cores; results do not depend on it
