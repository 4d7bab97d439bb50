# skeleton_tracker/msg/Skeleton (ROS 1: skeleton_tracker/Skeleton)
# One tracked person in one camera frame.
std_msgs/Header header        # stamp, frame_id = camera optical frame
string uuid                   # one tracked person; a new uuid after tracking is lost
int32 user_id
skeleton_tracker/Joint[] joints
