<?xml version="1.0"?>
<!-- The paper's robot: a Pioneer 3DX (body 0.455 x 0.381 x 0.237 m, wheels 0.195 m) with a SICK 2D
     lidar on the top plate, an ARS408 radar at the front bumper and a colour + depth camera on a
     mast. Plain URDF (Debian packages no xacro): edit the three mount joints for another robot,
     or pass pioneer3dx.launch robot_description:=your.urdf. Frames as the nodes expect them:
     base_link (REP 103, on the floor under the axle centre), laser (scan frame), radar (ARS408:
     x = DistLong, y = DistLat), camera_link and camera_color_optical_frame (REP 103 optical). -->
<robot name="pioneer3dx">
  <material name="red"><color rgba="0.8 0.1 0.1 1"/></material>
  <material name="black"><color rgba="0.1 0.1 0.1 1"/></material>
  <material name="grey"><color rgba="0.6 0.6 0.6 1"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="-0.045 0 0.1485"/>
      <geometry><box size="0.455 0.381 0.237"/></geometry>
      <material name="red"/>
    </visual>
  </link>
  <link name="left_wheel">
    <visual>
      <origin rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.0975" length="0.047"/></geometry>
      <material name="black"/>
    </visual>
  </link>
  <joint name="left_wheel_mount" type="fixed">
    <parent link="base_link"/><child link="left_wheel"/>
    <origin xyz="0 0.165 0.0975"/>
  </joint>
  <link name="right_wheel">
    <visual>
      <origin rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.0975" length="0.047"/></geometry>
      <material name="black"/>
    </visual>
  </link>
  <joint name="right_wheel_mount" type="fixed">
    <parent link="base_link"/><child link="right_wheel"/>
    <origin xyz="0 -0.165 0.0975"/>
  </joint>

  <!-- SICK LMS1xx on the top plate: the scan plane 0.30 m above the floor -->
  <link name="laser">
    <visual>
      <origin xyz="0 0 -0.03"/>
      <geometry><cylinder radius="0.05" length="0.12"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <joint name="laser_mount" type="fixed">
    <parent link="base_link"/><child link="laser"/>
    <origin xyz="0.16 0 0.30" rpy="0 0 0"/>
  </joint>

  <!-- Continental ARS408-21 at the front bumper, looking forward -->
  <link name="radar">
    <visual>
      <origin xyz="-0.02 0 0"/>
      <geometry><box size="0.04 0.14 0.09"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <joint name="radar_mount" type="fixed">
    <parent link="base_link"/><child link="radar"/>
    <origin xyz="0.21 0 0.15" rpy="0 0 0"/>
  </joint>

  <!-- colour + depth camera on a mast: camera_link (x forward) and its optical frame -->
  <link name="camera_link">
    <visual>
      <geometry><box size="0.025 0.09 0.025"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <joint name="camera_mount" type="fixed">
    <parent link="base_link"/><child link="camera_link"/>
    <origin xyz="0.10 0 0.55" rpy="0 0 0"/>
  </joint>
  <link name="camera_color_optical_frame"/>
  <joint name="camera_optical" type="fixed">
    <parent link="camera_link"/><child link="camera_color_optical_frame"/>
    <origin rpy="-1.5707963 0 -1.5707963"/>
  </joint>
</robot>
