<robot name="huge">
  <link name="a"/><link name="b"/><link name="c"/>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="1e300 -1e300 5e-324" rpy="1e308 -0 1e-310"/><axis xyz="1e300 1e300 0"/>
    <limit lower="-1e308" upper="1e308" effort="1e308" velocity="1e308"/></joint>
  <joint name="j2" type="prismatic"><parent link="b"/><child link="c"/>
    <axis xyz="5e-324 0 0"/><limit lower="-1.7976931348623157e308" upper="1.7976931348623157e308" effort="-1" velocity="-0"/></joint>
</robot>
