# A LeRobot v3.0 dataset (meta/, data/ parquet, videos/ H.264 mp4), at the camera rate; the
# augmenter named by export.augment decides the pairing and each copy becomes an episode.
kind: lerobot
root: ???
# LeRobot task string of each episode; {object} and {task} are filled from meta.yaml/dataset.yaml.
task: "put the {object} in the drawer"
robot_type: null
# H.264 quality (0 = best, 51 = worst); 18 is visually lossless.
crf: 18
