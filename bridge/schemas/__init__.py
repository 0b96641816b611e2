"""Message schemas of the skyground bus: one definition per topic, like PX4's ``msg/``.

``keys`` holds the key templates, ``clock`` the lockstep protocol. Payload schemas of the
data topics (state, network, mission) live beside them in this package, each declared once
through ``codec`` (wire types on the dataclass fields; docs/bus.md, "Declaring a payload").
"""
