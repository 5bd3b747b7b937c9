"""The QoS profiles of snare_ros's topics, chosen once here so publishers and subscribers agree.

Camera frames are reliable with a short history: a reliable publisher also serves best-effort
subscribers (rviz, image viewers), and a depth of 5 (one second at 5 Hz) drops old frames instead of
queueing them, while a subscriber that matches four topics by stamp rarely loses one part of a frame.
Segmented views use it too: the grounder wants the newest one, and a deep history of ~0.3 MB views
swamps a lossy network link with repairs.
Results are reliable with a deep history, since every expression must get its answer. Requests to the
grounder, and a client's subscription to its answers, keep every message (KEEP_EVERY), so that in a burst
only a publisher's own history can drop one.
Scene descriptions are latched (transient local) for late joiners.
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

SENSOR = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
RESULTS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
KEEP_EVERY = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# An action's goal, result and cancel services with KEEP_EVERY: rclpy's default keeps 10, so a burst of goals
# from one client would lose all but the last 10 before they were sent.
ACTION_KEEP_EVERY = {f"{name}_service_qos_profile": KEEP_EVERY for name in ("goal", "result", "cancel")}
