"""solonav on ROS 1: the SoLo planner, the simulator, the global planner and a map server as ROS nodes.

The layer sits on top of solonav: nothing else imports it. :mod:`solonav.ros.core` is the ROS-agnostic
conversion (message fields <-> solonav types) that a ROS 2 wrapper would reuse; the ``*_node`` modules are thin
rospy wrappers around it. Importing this package does not import rospy; :func:`solonav.ros.rosenv.import_rospy`
does, finding Debian's ROS packages (``/usr/lib/python3/dist-packages``) for a virtual environment that lacks them.
"""
