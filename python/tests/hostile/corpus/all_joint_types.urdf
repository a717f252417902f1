<?xml version="1.0"?>
<robot name="all_types">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="l4"/>
  <link name="tool"/><link name="float_child"/><link name="plane_child"/><link name="finger"/>
  <joint name="rev" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.3" rpy="0 0 0.5"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="cont" type="continuous"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.2 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 1 0"/></joint>
  <joint name="pris" type="prismatic"><parent link="l2"/><child link="l3"/>
    <origin xyz="0 0.1 0"/><axis xyz="1 0 0"/><limit lower="0" upper="0.5" effort="10" velocity="0.2"/></joint>
  <joint name="rev2" type="revolute"><parent link="l3"/><child link="l4"/>
    <origin xyz="0 0 0.1" rpy="0.1 0.2 0.3"/><axis xyz="0.6 0 0.8"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="tool_mount" type="fixed"><parent link="l4"/><child link="tool"/><origin xyz="0 0 0.05"/></joint>
  <joint name="free" type="floating"><parent link="base"/><child link="float_child"/></joint>
  <joint name="plane" type="planar"><parent link="base"/><child link="plane_child"/></joint>
  <joint name="mimic_finger" type="prismatic"><parent link="tool"/><child link="finger"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="1" velocity="1"/>
    <mimic joint="pris" multiplier="2" offset="0"/></joint>
</robot>
