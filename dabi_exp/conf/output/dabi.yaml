# A dabi recording (dataset.yaml + episode_NNNN/, the format every dabi-exp app reads).
kind: dabi
root: ???
