<robot name="seaarm2">
  <link name="frame0">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="frame1_joint">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="frame1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="frame2">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="frame3">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="frame4_joint">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="frame4">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="frame5_joint">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="frame5">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="frame6">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="frame7_joint">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="frame7">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="camera">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="frame9">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="gripper_joint">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="gripper">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="gripper_actuator">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="q1" type="revolute">
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <parent link="frame0"/>
    <child link="frame1_joint"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="0" velocity="0.6"/>
  </joint>
  <joint name="frame1_fixed" type="fixed">
    <origin xyz="0 0 0.1454" rpy="0 -0 0"/>
    <parent link="frame1_joint"/>
    <child link="frame1"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0" effort="0" velocity="0"/>
  </joint>
  <joint name="frame2_fixed" type="fixed">
    <origin xyz="0.000000000000000011124434706744068 0.0501 0" rpy="0 -0 1.5707963267948963"/>
    <parent link="frame1"/>
    <child link="frame2"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0" effort="0" velocity="0"/>
  </joint>
  <joint name="frame3_fixed" type="fixed">
    <origin xyz="0 -0 0.08" rpy="1.5707963267948963 -0 -1.5707963267948963"/>
    <parent link="frame2"/>
    <child link="frame3"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0" effort="0" velocity="0"/>
  </joint>
  <joint name="q2" type="revolute">
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <parent link="frame3"/>
    <child link="frame4_joint"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.9" upper="1.9" effort="0" velocity="0.6"/>
  </joint>
  <joint name="frame4_fixed" type="fixed">
    <origin xyz="0.112 0 0" rpy="0 -0 0"/>
    <parent link="frame4_joint"/>
    <child link="frame4"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0" effort="0" velocity="0"/>
  </joint>
  <joint name="q3" type="revolute">
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <parent link="frame4"/>
    <child link="frame5_joint"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.4" upper="2.4" effort="0" velocity="0.6"/>
  </joint>
  <joint name="frame5_fixed" type="fixed">
    <origin xyz="0.08 0 0" rpy="-1.5707963267948963 -0 0"/>
    <parent link="frame5_joint"/>
    <child link="frame5"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0" effort="0" velocity="0"/>
  </joint>
  <joint name="frame6_fixed" type="fixed">
    <origin xyz="0.000000000000000011124434706744068 -0.0501 0" rpy="-1.5707963267948963 -0 -1.5707963267948963"/>
    <parent link="frame5"/>
    <child link="frame6"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0" effort="0" velocity="0"/>
  </joint>
  <joint name="q4" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 -1.5707963267948963"/>
    <parent link="frame6"/>
    <child link="frame7_joint"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="0" velocity="1"/>
  </joint>
  <joint name="frame7_fixed" type="fixed">
    <origin xyz="0 0 0.143" rpy="-1.5707963267948963 -0 0"/>
    <parent link="frame7_joint"/>
    <child link="frame7"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0" effort="0" velocity="0"/>
  </joint>
  <joint name="camera_fixed" type="fixed">
    <origin xyz="0.000000000000000013322676295501878 -0.06 0.025" rpy="1.5707963267948963 -0 -1.5707963267948963"/>
    <parent link="frame7"/>
    <child link="camera"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0" effort="0" velocity="0"/>
  </joint>
  <joint name="frame9_fixed" type="fixed">
    <origin xyz="0 0 0" rpy="-1.5707963267948963 -0 0"/>
    <parent link="camera"/>
    <child link="frame9"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0" effort="0" velocity="0"/>
  </joint>
  <joint name="gripper_gripper" type="revolute">
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <parent link="frame9"/>
    <child link="gripper_joint"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1.05" effort="0" velocity="0.8"/>
    <mimic joint="gripper" multiplier="0.5" offset="0"/>
  </joint>
  <joint name="gripper_fixed" type="fixed">
    <origin xyz="0.04 0 0.06" rpy="-1.5707963267948963 -0 0"/>
    <parent link="gripper_joint"/>
    <child link="gripper"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0" effort="0" velocity="0"/>
  </joint>
  <joint name="gripper" type="revolute">
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <parent link="frame9"/>
    <child link="gripper_actuator"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1.05" effort="0" velocity="0.8"/>
  </joint>
</robot>