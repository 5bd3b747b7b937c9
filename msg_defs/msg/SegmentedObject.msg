# One object found in one camera view.

# Object id, stable across vantage points: the same physical object keeps its id after the
# camera moves (associated by world-frame position). Ids start at 1.
uint32 id

# Axis-aligned bounding box of the mask in image pixels (x_offset, y_offset, width, height).
sensor_msgs/RegionOfInterest box

# Binary mask of the box's pixels only (box.width x box.height, mono8): 255 on the object, 0
# elsewhere. Full-resolution masks made a view ~0.9 MB, too much for a network link at 5 Hz;
# snare_ros.ros_io.full_mask pastes it into an image of the frame's size.
sensor_msgs/Image mask

# Square RGB crop (rgb8) of the object with the background replaced by the neutral grey the
# training renders use, padded to a square and resized to the segmenter's crop_size.
sensor_msgs/Image crop

# Centre of the object's visible 3D points in the world frame, metres.
geometry_msgs/Point centroid

# Size of the object's axis-aligned 3D box in the world frame, metres (x, y, z), of its visible points.
geometry_msgs/Vector3 extent

# Height of its highest visible point above the table plane, metres: its height, even from a high view
# that hides its bottom (which shortens extent.z).
float32 height

# Number of mask pixels.
uint32 pixel_count

# True when the mask touches the image border: the object is cut and its crop is partial.
bool truncated
