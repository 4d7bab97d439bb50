# skeleton_tracker/joint_message: the older ROS 1 form of Joint (same fields).
string name                   # one of the 15 joint names
geometry_msgs/Pose pose       # camera frame, metres
float32 confidence            # 0..1; 0 = not tracked
