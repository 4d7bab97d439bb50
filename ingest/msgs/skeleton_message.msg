# skeleton_tracker/skeleton_message: the older ROS 1 form of Skeleton (same fields).
std_msgs/Header header        # stamp, frame_id = camera optical frame
string uuid                   # one tracked person; a new uuid after tracking is lost
int32 user_id
skeleton_tracker/joint_message[] joints
