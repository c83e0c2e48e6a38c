# A dabi recording (dataset.yaml + episode_NNNN/, the format every dabi-exp app reads).
kind: dabi
root: ???
# input=ros2: each camera as one H.264 video.mp4 (plays in a browser; lossy) instead of the bag's
# JPEG/PNG frames copied byte for byte.
video: false
