# Keypoints of a human operator for teleoperation, on /teleop/human_pose.
#
# Frame (header.frame_id, normally "operator"): the operator's body frame, origin at the
# pelvis, x forward, y to the operator's left, z up, metres. Keypoint names follow the
# SMPL convention: pelvis, spine3 (torso), neck, head, left_shoulder, right_shoulder,
# left_elbow, right_elbow, left_wrist, right_wrist, left_hand, right_hand.
# Invariants: positions has the length of keypoint_names; orientations is either empty
# or the same length (unit quaternions x y z w, operator-frame-from-keypoint, as in
# geometry_msgs; all zeros: unknown for that keypoint); confidence is
# empty or the same length, each in [0, 1].

std_msgs/Header header          # stamp: capture time of the pose

string[] keypoint_names
geometry_msgs/Point[] positions
geometry_msgs/Quaternion[] orientations
float32[] confidence
