<?xml version='1.0' encoding='UTF-8'?>
<robot name="paper">
  <!-- powerhead closed-loop URDF of a 1T2R (3-RPS) head: see urdf/README.md -->
  <material name="frame">
    <color rgba="0.55 0.57 0.60 1"/>
  </material>
  <material name="cylinder">
    <color rgba="0.25 0.45 0.75 1"/>
  </material>
  <material name="rod">
    <color rgba="0.80 0.82 0.85 1"/>
  </material>
  <material name="platform">
    <color rgba="0.70 0.55 0.30 1"/>
  </material>
  <material name="spindle">
    <color rgba="0.30 0.30 0.32 1"/>
  </material>
  <link name="world">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0"/>
      <inertia ixx="0.0" ixy="0" ixz="0" iyy="0.0" iyz="0" izz="0.0"/>
    </inertial>
  </link>
  <joint name="world_joint" type="fixed">
    <parent link="world"/>
    <child link="static_platform"/>
    <origin xyz="0 0 0" rpy="3.141592653589793 0.0 0.0"/>
  </joint>
  <link name="static_platform">
    <inertial>
      <origin xyz="0.0 0.0 -0.065" rpy="0 0 0"/>
      <mass value="64.38501720982248"/>
      <inertia ixx="1.4056054069619368" ixy="0" ixz="0" iyy="1.4056054069619368" iyz="0" izz="2.8015530613424002"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.065" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.295" length="0.03"/>
      </geometry>
      <material name="frame"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 -0.065" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.295" length="0.03"/>
      </geometry>
    </collision>
  </link>
  <link name="leg1_cylinder">
    <inertial>
      <origin xyz="0.0 0.0 0.19" rpy="0 0 0"/>
      <mass value="18.977026043458164"/>
      <inertia ixx="0.2379639994907806" ixy="0" ixz="0" iyy="0.2379639994907806" iyz="0" izz="0.01921423886900139"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.19" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.045" length="0.38"/>
      </geometry>
      <material name="cylinder"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.19" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.045" length="0.38"/>
      </geometry>
    </collision>
  </link>
  <joint name="R1" type="revolute">
    <parent link="static_platform"/>
    <child link="leg1_cylinder"/>
    <origin xyz="1.5308084989341915e-17 -0.25 0.0" rpy="0.0 0.0 -1.5707963267948966"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.20943951023931956" upper="0.05235987755982989" effort="0.0" velocity="10.0"/>
  </joint>
  <link name="leg1_rod">
    <inertial>
      <origin xyz="0.0 0.0 -0.2" rpy="0 0 0"/>
      <mass value="6.16537558266997"/>
      <inertia ixx="0.08316834770372512" ixy="0" ixz="0" iyy="0.08316834770372512" iyz="0" izz="0.001926679869584366"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.2" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.025" length="0.4"/>
      </geometry>
      <material name="rod"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 -0.2" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.025" length="0.4"/>
      </geometry>
    </collision>
  </link>
  <joint name="P1" type="prismatic">
    <parent link="leg1_cylinder"/>
    <child link="leg1_rod"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.4" upper="0.915" effort="20000.0" velocity="0.25"/>
  </joint>
  <link name="leg2_cylinder">
    <inertial>
      <origin xyz="0.0 0.0 0.19" rpy="0 0 0"/>
      <mass value="18.977026043458164"/>
      <inertia ixx="0.2379639994907806" ixy="0" ixz="0" iyy="0.2379639994907806" iyz="0" izz="0.01921423886900139"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.19" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.045" length="0.38"/>
      </geometry>
      <material name="cylinder"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.19" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.045" length="0.38"/>
      </geometry>
    </collision>
  </link>
  <joint name="R2" type="revolute">
    <parent link="static_platform"/>
    <child link="leg2_cylinder"/>
    <origin xyz="0.21650635094610968 0.12499999999999996 0.0" rpy="0.0 0.0 0.5235987755982987"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.20943951023931956" upper="0.05235987755982989" effort="0.0" velocity="10.0"/>
  </joint>
  <link name="leg2_rod">
    <inertial>
      <origin xyz="0.0 0.0 -0.2" rpy="0 0 0"/>
      <mass value="6.16537558266997"/>
      <inertia ixx="0.08316834770372512" ixy="0" ixz="0" iyy="0.08316834770372512" iyz="0" izz="0.001926679869584366"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.2" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.025" length="0.4"/>
      </geometry>
      <material name="rod"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 -0.2" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.025" length="0.4"/>
      </geometry>
    </collision>
  </link>
  <joint name="P2" type="prismatic">
    <parent link="leg2_cylinder"/>
    <child link="leg2_rod"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.4" upper="0.915" effort="20000.0" velocity="0.25"/>
  </joint>
  <link name="leg3_cylinder">
    <inertial>
      <origin xyz="0.0 0.0 0.19" rpy="0 0 0"/>
      <mass value="18.977026043458164"/>
      <inertia ixx="0.2379639994907806" ixy="0" ixz="0" iyy="0.2379639994907806" iyz="0" izz="0.01921423886900139"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.19" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.045" length="0.38"/>
      </geometry>
      <material name="cylinder"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.19" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.045" length="0.38"/>
      </geometry>
    </collision>
  </link>
  <joint name="R3" type="revolute">
    <parent link="static_platform"/>
    <child link="leg3_cylinder"/>
    <origin xyz="-0.21650635094610962 0.12500000000000008 0.0" rpy="0.0 0.0 2.617993877991494"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.20943951023931956" upper="0.05235987755982989" effort="0.0" velocity="10.0"/>
  </joint>
  <link name="leg3_rod">
    <inertial>
      <origin xyz="0.0 0.0 -0.2" rpy="0 0 0"/>
      <mass value="6.16537558266997"/>
      <inertia ixx="0.08316834770372512" ixy="0" ixz="0" iyy="0.08316834770372512" iyz="0" izz="0.001926679869584366"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.2" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.025" length="0.4"/>
      </geometry>
      <material name="rod"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 -0.2" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.025" length="0.4"/>
      </geometry>
    </collision>
  </link>
  <joint name="P3" type="prismatic">
    <parent link="leg3_cylinder"/>
    <child link="leg3_rod"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.4" upper="0.915" effort="20000.0" velocity="0.25"/>
  </joint>
  <link name="leg1_s1_y_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06"/>
    </inertial>
  </link>
  <joint name="S1_y" type="revolute">
    <parent link="leg1_rod"/>
    <child link="leg1_s1_y_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="0.0" velocity="10.0"/>
  </joint>
  <link name="leg1_s1_x_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06"/>
    </inertial>
  </link>
  <joint name="S1_x" type="revolute">
    <parent link="leg1_s1_y_link"/>
    <child link="leg1_s1_x_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0.0" velocity="10.0"/>
  </joint>
  <link name="leg1_s1_z_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06"/>
    </inertial>
  </link>
  <joint name="S1_z" type="revolute">
    <parent link="leg1_s1_x_link"/>
    <child link="leg1_s1_z_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="0.0" velocity="10.0"/>
  </joint>
  <link name="moving_platform">
    <inertial>
      <origin xyz="0.0 0.0 0.065" rpy="0 0 0"/>
      <mass value="55.950783412729976"/>
      <inertia ixx="1.0620158076528812" ixy="0" ixz="0" iyy="1.0620158076528812" iyz="0" izz="2.1156389977938526"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.065" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.275" length="0.03"/>
      </geometry>
      <material name="platform"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.065" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.275" length="0.03"/>
      </geometry>
    </collision>
  </link>
  <joint name="platform_joint" type="fixed">
    <parent link="leg1_s1_z_link"/>
    <child link="moving_platform"/>
    <origin xyz="-0.25 0.0 0.0" rpy="0.0 0.0 1.5707963267948966"/>
  </joint>
  <link name="platform_anchor1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0"/>
      <inertia ixx="0.0" ixy="0" ixz="0" iyy="0.0" iyz="0" izz="0.0"/>
    </inertial>
  </link>
  <joint name="platform_anchor1_joint" type="fixed">
    <parent link="moving_platform"/>
    <child link="platform_anchor1"/>
    <origin xyz="0 0 0" rpy="0.0 0.0 -1.5707963267948966"/>
  </joint>
  <link name="platform_anchor2">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0"/>
      <inertia ixx="0.0" ixy="0" ixz="0" iyy="0.0" iyz="0" izz="0.0"/>
    </inertial>
  </link>
  <joint name="platform_anchor2_joint" type="fixed">
    <parent link="moving_platform"/>
    <child link="platform_anchor2"/>
    <origin xyz="0 0 0" rpy="0.0 0.0 0.5235987755982987"/>
  </joint>
  <link name="platform_anchor3">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0"/>
      <inertia ixx="0.0" ixy="0" ixz="0" iyy="0.0" iyz="0" izz="0.0"/>
    </inertial>
  </link>
  <joint name="platform_anchor3_joint" type="fixed">
    <parent link="moving_platform"/>
    <child link="platform_anchor3"/>
    <origin xyz="0 0 0" rpy="0.0 0.0 2.617993877991494"/>
  </joint>
  <link name="spindle">
    <inertial>
      <origin xyz="0.0 0.0 0.29175" rpy="0 0 0"/>
      <mass value="51.80395179582615"/>
      <inertia ixx="1.516440892184283" ixy="0" ixz="0" iyy="1.516440892184283" iyz="0" izz="0.09324711323248706"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.29175" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.5835"/>
      </geometry>
      <material name="spindle"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.29175" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.5835"/>
      </geometry>
    </collision>
  </link>
  <joint name="spindle_joint" type="fixed">
    <parent link="moving_platform"/>
    <child link="spindle"/>
    <origin xyz="0.0 0.0 -0.1" rpy="0 0 0"/>
  </joint>
  <link name="tool">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0"/>
      <inertia ixx="0.0" ixy="0" ixz="0" iyy="0.0" iyz="0" izz="0.0"/>
    </inertial>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="moving_platform"/>
    <child link="tool"/>
    <origin xyz="0.0 0.0 0.4835" rpy="0 0 0"/>
  </joint>
  <loop_joint name="S2" type="spherical">
    <link1 link="leg2_rod" xyz="0 0 0" rpy="0 0 0"/>
    <link2 link="platform_anchor2" xyz="0.25 0.0 0.0" rpy="0 0 0"/>
  </loop_joint>
  <loop_joint name="S3" type="spherical">
    <link1 link="leg3_rod" xyz="0 0 0" rpy="0 0 0"/>
    <link2 link="platform_anchor3" xyz="0.25 0.0 0.0" rpy="0 0 0"/>
  </loop_joint>
  <powerhead version="2">
    <limits alpha_max="0.7853981633974483" beta_max="1.5707963267948966" delta_min="0.15" z_tool_max="1.25"/>
    <bodies density="7850.0"/>
    <home>
      <joint name="R1" value="0.0"/>
      <joint name="P1" value="0.6575"/>
      <joint name="R2" value="0.0"/>
      <joint name="P2" value="0.6575"/>
      <joint name="R3" value="0.0"/>
      <joint name="P3" value="0.6575"/>
      <joint name="S1_y" value="-0.0"/>
      <joint name="S1_x" value="0.0"/>
      <joint name="S1_z" value="0.0"/>
    </home>
  </powerhead>
  <mujoco>
    <compiler fusestatic="false" discardvisual="false"/>
  </mujoco>
</robot>
