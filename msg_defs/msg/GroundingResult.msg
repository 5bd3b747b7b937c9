# The answer to one referring expression.

# Status codes.
uint8 STATUS_OK = 0
# The answer was given but its probability is below the grounder's confidence threshold.
uint8 STATUS_UNSURE = 1
# The expression was empty, whitespace only, or had no usable characters.
uint8 STATUS_BAD_EXPRESSION = 2
# No object was visible on the table.
uint8 STATUS_NO_OBJECTS = 3
# Only one object was visible: it is returned, but nothing was chosen between candidates.
uint8 STATUS_SINGLE_OBJECT = 4
# The arm could not reach the second vantage point; the answer comes from fewer views.
uint8 STATUS_VANTAGE_UNREACHABLE = 5
# No camera frame or segmented view arrived in time.
uint8 STATUS_CAMERA_TIMEOUT = 6
# Any other failure; see message.
uint8 STATUS_ERROR = 7
# The client cancelled the goal (snare_msgs/action/Ground) before it was answered.
uint8 STATUS_CANCELED = 8
# The grounder was stopped before it could answer: ask again when it is back.
uint8 STATUS_SHUTDOWN = 9

# Stamp of the moment the answer was published; frame_id is the world frame.
std_msgs/Header header

# The request this answers: the grounder's start time (ms since the epoch) * 1,000,000 + the number of
# requests (topic messages and action goals) it took before this one. Unique across restarts.
uint64 request_id

# The expression exactly as the grounder received it: a topic client matches its answers by it.
string received_expression

# The expression as grounded: control characters dropped, whitespace folded, cut to max_expression_chars.
string expression

# One of the STATUS_* codes above and a human-readable explanation.
uint8 status
string message

# Id of the chosen object (SegmentedObject.id); 0 when nothing was chosen.
uint32 chosen_id

# World-frame centroid of the chosen object, metres.
geometry_msgs/Point chosen_position

# Ids of all candidates and the model's probability for each (same order; sums to 1).
uint32[] candidate_ids
float32[] probabilities

# Estimated view index (0-7, 45 degree steps of azimuth) of each crop, candidate-major:
# estimated_views[c * num_views + v] is candidate c seen in view v; -1 where not estimated.
int8[] estimated_views

# Number of camera views used for the decision and the vantage points visited.
uint32 num_views
string[] vantage_points

# Wall-clock seconds spent: waiting for perception, waiting for the arm's moves (a move that set off while
# a view was rendered and segmented counts from the end of that look), running the model, in total.
float32 perception_time
float32 motion_time
float32 model_time
float32 total_time

# Where the time went, seconds (benchmarks/pipeline.py): the arm's moves in simulated seconds; waiting for
# the arm to take a goal (while it ends the previous answer's pre-grasp); per look, waiting for a frame
# captured after the call, rendering it, transport (camera to segmenter to grounder) and segmentation;
# the model's encoding (crops and text) and head; building the result before it is published.
float32 motion_sim_time
float32 arm_wait_time
float32 frame_wait_time
float32 render_time
float32 transport_time
float32 segmentation_time
float32 encoding_time
float32 head_time
float32 publication_time
