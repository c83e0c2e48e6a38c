# A dabi recording (dataset.yaml + episode_NNNN/), e.g. to export it with output=lerobot.
kind: dabi
path: ???
