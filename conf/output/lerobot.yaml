# A LeRobot v3.0 dataset (meta/, data/ parquet, videos/ H.264 mp4), at the cameras' nominal rate;
# the augmenter named by export.augment decides the pairing and each copy becomes an episode.
kind: lerobot
root: ???
# LeRobot task string of each episode; {object} and {task} are filled from meta.yaml/dataset.yaml.
task: "put the {object} in the drawer"
robot_type: null
# H.264 quality (0 = best, 51 = worst); 18 is visually lossless.
crf: 18
# LeRobot stores one whole-number fps per dataset. null = the rig's nominal rate: the whole number
# nearest the cameras' rates in dataset.yaml (measured 100.239 and 99.831 Hz -> 100).
fps: null
# Refuse the export when a camera's rate is further than this (relative) from fps: LeRobot's
# timestamp (frame_index / fps) drifts from that camera's own clock by this fraction of an episode.
# The native stamps are kept in the dabi.camera_time.<camera> columns either way.
fps_tolerance: 0.01
