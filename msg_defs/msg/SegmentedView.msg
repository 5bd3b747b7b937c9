# Every object segmented in one camera view.

# Stamp of the colour/depth frame the objects come from; frame_id is the camera's optical frame.
std_msgs/Header header

# World-frame pose of the camera's optical frame (x right, y down, z forward) at that stamp.
geometry_msgs/Pose camera_pose

# The objects on the table; empty when the table is clear (a view is published even then).
SegmentedObject[] objects

# System-clock times, for the timing breakdown: the camera published the frame's colour image, the
# segmenter had every part of the frame, the segmenter finished it.
builtin_interfaces/Time frame_published
builtin_interfaces/Time frame_received
builtin_interfaces/Time segmented
