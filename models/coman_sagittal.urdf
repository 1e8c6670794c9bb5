<?xml version="1.0"?>
<!--
  COMAN sagittal lower body (Spyrakos-Papastavridis et al., ASME JMR 2018, Table 2).

  Frames: x forward, y left, z up; every sagittal joint rotates about +y, so a positive
  angle turns the child's -z axis backwards (hip extension, knee flexion, ankle plantar-
  flexion of the foot relative to the shank).  All joints at zero = upright, straight legs.

  Sources (see docs/parameters.md, docs/model.md):
   - masses, pitch inertias (y entry, about the CoM), heights 0.062/0.201/0.226/0.301 m:
     paper Table 2 (one leg's values; "2*m" in the table means two legs).
   - CoM heights of thigh/shank/foot: public COMAN URDF (iit-coman-ros-pkg legs.urdf.xacro);
     their x/y offsets there are ~1 mm and are set to zero (sagittal model).
   - upper-body CoM height above the hip: not published; 0.140 m chosen (docs/model.md).
   - joint limits, hip lateral offset 0.0726 m, velocity/effort limits: same public URDF.
  The lateral (stiff) joints are not modelled: the lateral offsets do not enter the
  sagittal dynamics.
-->
<robot name="coman_sagittal">
  <link name="upper_body">
    <inertial>
      <origin xyz="0 0 0.140" rpy="0 0 0"/>
      <mass value="5.54"/>
      <inertia ixx="0.0253" ixy="0" ixz="0" iyy="0.0085" iyz="0" izz="0.0216"/>
    </inertial>
  </link>
  <link name="upper_body_top"/>
  <joint name="upper_body_top_fixed" type="fixed">
    <parent link="upper_body"/>
    <child link="upper_body_top"/>
    <origin xyz="0 0 0.301" rpy="0 0 0"/>
  </joint>

  <!-- ===================== left leg ===================== -->
  <link name="l_thigh">
    <inertial>
      <origin xyz="0 0 -0.133" rpy="0 0 0"/>
      <mass value="2.77"/>
      <inertia ixx="0.0144" ixy="0" ixz="0" iyy="0.0144" iyz="0" izz="0.0007"/>
    </inertial>
  </link>
  <link name="l_shank">
    <inertial>
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <mass value="2.47"/>
      <inertia ixx="0.0154" ixy="0" ixz="0" iyy="0.0148" iyz="0" izz="0.0012"/>
    </inertial>
  </link>
  <link name="l_foot">
    <inertial>
      <origin xyz="0 0 -0.043" rpy="0 0 0"/>
      <mass value="0.63"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0012" iyz="0" izz="0.0009"/>
    </inertial>
  </link>
  <link name="l_sole"/>
  <link name="l_ft_sensor"/>
  <joint name="l_hip_pitch" type="revolute">
    <parent link="upper_body"/>
    <child link="l_thigh"/>
    <origin xyz="0 0.0726 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.9199" upper="0.7854" effort="50" velocity="4.0"/>
  </joint>
  <joint name="l_knee_pitch" type="revolute">
    <parent link="l_thigh"/>
    <child link="l_shank"/>
    <origin xyz="0 0 -0.226" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.1745" upper="1.9199" effort="50" velocity="4.0"/>
  </joint>
  <joint name="l_ankle_pitch" type="revolute">
    <parent link="l_shank"/>
    <child link="l_foot"/>
    <origin xyz="0 0 -0.201" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2217" upper="1.2217" effort="50" velocity="4.0"/>
  </joint>
  <joint name="l_sole_fixed" type="fixed">
    <parent link="l_foot"/>
    <child link="l_sole"/>
    <origin xyz="0 0 -0.062" rpy="0 0 0"/>
  </joint>
  <joint name="l_ft_sensor_fixed" type="fixed">
    <parent link="l_foot"/>
    <child link="l_ft_sensor"/>
    <origin xyz="0 0 -0.065" rpy="0 0 0"/>
  </joint>

  <!-- ===================== right leg ===================== -->
  <link name="r_thigh">
    <inertial>
      <origin xyz="0 0 -0.133" rpy="0 0 0"/>
      <mass value="2.77"/>
      <inertia ixx="0.0144" ixy="0" ixz="0" iyy="0.0144" iyz="0" izz="0.0007"/>
    </inertial>
  </link>
  <link name="r_shank">
    <inertial>
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <mass value="2.47"/>
      <inertia ixx="0.0154" ixy="0" ixz="0" iyy="0.0148" iyz="0" izz="0.0012"/>
    </inertial>
  </link>
  <link name="r_foot">
    <inertial>
      <origin xyz="0 0 -0.043" rpy="0 0 0"/>
      <mass value="0.63"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0012" iyz="0" izz="0.0009"/>
    </inertial>
  </link>
  <link name="r_sole"/>
  <link name="r_ft_sensor"/>
  <joint name="r_hip_pitch" type="revolute">
    <parent link="upper_body"/>
    <child link="r_thigh"/>
    <origin xyz="0 -0.0726 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.9199" upper="0.7854" effort="50" velocity="4.0"/>
  </joint>
  <joint name="r_knee_pitch" type="revolute">
    <parent link="r_thigh"/>
    <child link="r_shank"/>
    <origin xyz="0 0 -0.226" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.1745" upper="1.9199" effort="50" velocity="4.0"/>
  </joint>
  <joint name="r_ankle_pitch" type="revolute">
    <parent link="r_shank"/>
    <child link="r_foot"/>
    <origin xyz="0 0 -0.201" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2217" upper="1.2217" effort="50" velocity="4.0"/>
  </joint>
  <joint name="r_sole_fixed" type="fixed">
    <parent link="r_foot"/>
    <child link="r_sole"/>
    <origin xyz="0 0 -0.062" rpy="0 0 0"/>
  </joint>
  <joint name="r_ft_sensor_fixed" type="fixed">
    <parent link="r_foot"/>
    <child link="r_ft_sensor"/>
    <origin xyz="0 0 -0.065" rpy="0 0 0"/>
  </joint>
</robot>
