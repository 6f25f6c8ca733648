<robot name="eca_arm5e_on_girona500">
  <link name="girona500">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="shoulder_joint">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="shoulder">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="elbow_joint">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="elbow">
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
  <link name="wrist_joint">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="wrist">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="claw">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="base_fixed" type="fixed">
    <origin xyz="0 0 0.95" rpy="3.141592653589793 -0 3.141592653589793"/>
    <parent link="girona500"/>
    <child link="base"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0" effort="0" velocity="0"/>
  </joint>
  <joint name="slew" type="revolute">
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <parent link="base"/>
    <child link="shoulder_joint"/>
    <axis xyz="-0 -0 -1"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0" velocity="0.5"/>
  </joint>
  <joint name="shoulder_fixed" type="fixed">
    <origin xyz="0.077 0 -0.13" rpy="-1.5707963267948963 -0 0"/>
    <parent link="shoulder_joint"/>
    <child link="shoulder"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0" effort="0" velocity="0"/>
  </joint>
  <joint name="shoulder" type="revolute">
    <origin xyz="0 0 0" rpy="0 -0 0.209"/>
    <parent link="shoulder"/>
    <child link="elbow_joint"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.2" upper="1.6" effort="0" velocity="0.5"/>
  </joint>
  <joint name="elbow_fixed" type="fixed">
    <origin xyz="0.44278 0 0" rpy="0 -0 0"/>
    <parent link="elbow_joint"/>
    <child link="elbow"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0" effort="0" velocity="0"/>
  </joint>
  <joint name="elbow" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 -1.3087963267948965"/>
    <parent link="elbow"/>
    <child link="frame4_joint"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="2.6" effort="0" velocity="0.5"/>
  </joint>
  <joint name="frame4_fixed" type="fixed">
    <origin xyz="0.077 0 0" rpy="-1.5707963267948963 -0 0"/>
    <parent link="frame4_joint"/>
    <child link="frame4"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0" effort="0" velocity="0"/>
  </joint>
  <joint name="wrist_roll" type="revolute">
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <parent link="frame4"/>
    <child link="wrist_joint"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="0" velocity="0.5"/>
  </joint>
  <joint name="wrist_fixed" type="fixed">
    <origin xyz="0 0 0.32" rpy="0 -0 0"/>
    <parent link="wrist_joint"/>
    <child link="wrist"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0" effort="0" velocity="0"/>
  </joint>
  <joint name="claw_fixed" type="fixed">
    <origin xyz="0 0 0.07" rpy="0 -0 0"/>
    <parent link="wrist"/>
    <child link="claw"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0" effort="0" velocity="0"/>
  </joint>
</robot>