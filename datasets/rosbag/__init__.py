"""ROS 1 and ROS 2 bags: a recording read like an EuRoC folder (`recording`), its images, poses, and the writer."""
