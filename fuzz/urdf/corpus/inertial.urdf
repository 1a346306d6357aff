<?xml version="1.0"?>
<!-- a comment -->
<robot name="m"><link name="base"><inertial><origin xyz="0 0 0"/><mass value="1.5"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
<link name="c"/><joint name="f" type="fixed"><parent link="base"/><child link="c"/><origin xyz="1 2 3" rpy="3.14159 0 0"/></joint>
<link name="d"/><joint name="k" type="continuous"><parent link="c"/><child link="d"/><axis xyz="1 0 0"/></joint></robot>
