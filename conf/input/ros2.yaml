# rosbag2 recordings (MCAP or sqlite3, read with rosbags: no ROS install needed). One bag is one
# episode; input.path is a bag (directory with metadata.yaml, or a .mcap/.db3 file) or a directory
# of bags. Native rates are kept: nothing is resampled.
kind: ros2
path: ???
# sensor_msgs/JointState of each arm: position, velocity, effort -> angle, velocity, torque.
leader_topic: /leader/joint_states
follower_topic: /follower/joint_states
# camera name -> sensor_msgs/CompressedImage (JPEG/PNG) or sensor_msgs/Image (rgb8/bgr8/mono8) topic
cameras:
  overhead: /overhead/image_raw/compressed
  gripper: /gripper/image_raw/compressed
# Joint names in the 15-vector's order (4 arm joints, then the gripper), picked by name from each
# message; leader_joints / follower_joints override them for one arm when the arms' names differ.
joints: [joint1, joint2, joint3, joint4, gripper]
leader_joints: null
follower_joints: null
# header: message header stamps (the sensor's time); log: the bag's receive time.
stamp: header
# meta.yaml of every episode; a sidecar <bag>.yaml beside a bag (or meta.yaml inside a bag
# directory) overrides them per bag. trained: null = from the object's name (paper's Table I).
object: null
trained: null
task: put_in_drawer
