# Real recordings in the dabi-recording/1 format (docs/design.md §3), e.g. from a leader/follower pair.
kind: real
# Directory holding dataset.yaml and episode_*/ (required: source.root=DIR).
root: ???
