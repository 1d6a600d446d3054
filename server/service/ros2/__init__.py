"""zenstage as ROS 2 nodes see it, over rmw_zenoh: the formats (``formats.py``), the messages
(``messages.py``) and the node on a server's own Zenoh session (``node.py``)."""
