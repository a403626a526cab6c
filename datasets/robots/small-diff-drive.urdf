<?xml version="1.0"?>
<!-- A small differential-drive robot for cpnav's footprint tests (written for cpnav, MIT OR Apache-2.0).
     Ground footprint (hand-computed, see crates/sampling/tests/urdf_footprint.rs):
     base box 0.6 x 0.4 about the origin, plus a sensor box 0.2 x 0.4 on a fixed joint at
     (0.3, 0) turned by 90 degrees, its collision origin 0.1 further along the child x axis:
     hull (-0.3,-0.2) (0.3,-0.2) (0.5,0.0) (0.5,0.2) (-0.3,0.2). The wheels hang on continuous
     joints and are not part of the footprint. -->
<robot name="small_diff_drive">
  <link name="base_link">
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><box size="0.6 0.4 0.15"/></geometry>
    </collision>
  </link>
  <link name="sensor_mount">
    <collision>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <geometry><box size="0.2 0.4 0.1"/></geometry>
    </collision>
  </link>
  <joint name="sensor_joint" type="fixed">
    <parent link="base_link"/>
    <child link="sensor_mount"/>
    <origin xyz="0.3 0 0.2" rpy="0 0 1.5707963267948966"/>
  </joint>
  <link name="left_wheel">
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.08" length="0.04"/></geometry>
    </collision>
  </link>
  <joint name="left_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="left_wheel"/>
    <origin xyz="0 0.25 0.08" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
</robot>
