"""File formats: our recordings and results, the frame cache and H.264 video, and the converters to and
from ROS 2 bags and LeRobot datasets (``python -m dabi_exp.convert``)."""
