"""Small hand-written robot models shared by the robot and IK tests."""

#: two-link arm with one continuous (unlimited) joint, for unwrapping and conversion tests
CONTINUOUS_URDF = """<?xml version="1.0"?>
<robot name="cont">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.25 0 0"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.2 0 0"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="tip"/>
  <joint name="j1" type="continuous"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit effort="5" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.5 0 0"/><axis xyz="0 1 0"/>
    <limit effort="4" velocity="3" lower="-2" upper="2"/></joint>
  <joint name="tipj" type="fixed"><parent link="l2"/><child link="tip"/>
    <origin xyz="0.4 0 0"/></joint>
</robot>
"""


def joint_walk(robot, seed, n=5, step=0.6):
    """A seeded joint-space random walk of ``n`` waypoints (``Robot.random_walk``)."""
    return robot.random_walk(n, step, seed)
