"""The QoS profiles of snare_ros's topics, chosen once here so publishers and subscribers agree.

Camera frames are reliable with a short history: a reliable publisher also serves best-effort
subscribers (rviz, image viewers), and a depth of 5 (one second at 5 Hz) drops old frames instead of
queueing them, while a subscriber that matches four topics by stamp rarely loses one part of a frame.
Results are reliable with a deep history, since every expression must get its answer.
Scene descriptions are latched (transient local) for late joiners.
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

SENSOR = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
RESULTS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
