# Neighbour search backend (dlc.geometry.neighbors.build). kdtree = scipy cKDTree.
backend: kdtree
leafsize: 16
workers: -1
