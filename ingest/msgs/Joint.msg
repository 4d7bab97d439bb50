# skeleton_tracker/msg/Joint (ROS 1: skeleton_tracker/Joint)
string name                   # one of the 15 joint names
geometry_msgs/Pose pose       # camera frame, metres
float32 confidence            # 0..1; 0 = not tracked
