<robot name="crlf">
  <link name="p"/>
  <link name="q"/>
  <joint name="pq" type="revolute">
    <parent link="p"/>
    <child link="q"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="2" effort="3" velocity="4"/>
  </joint>
</robot>
