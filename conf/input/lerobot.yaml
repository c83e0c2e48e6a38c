# A LeRobot v3.0 dataset (meta/info.json, data/, videos/). It has one rate for everything, so the
# recording has ratio 1: only Method 1 (augment=downsample) has anything to pair.
# An export of dabi-exp comes back with its native stamps and each demo's meta.yaml (source, ...).
kind: lerobot
path: ???
# features holding the follower (state) and the leader (action) 15-vectors
state_key: observation.state
action_key: action
# meta.yaml of every episode (an export of dabi-exp carries them per episode already)
object: null
trained: null
joints: null
task: put_in_drawer
