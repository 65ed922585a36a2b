<!-- Made for sinew's tests (not a copy of a public file): one of each MJCF feature the reader
     handles, with MuJoCo's own poses of it recorded by bench/peers/mujoco_fk.py. -->
<mujoco model="features">
  <compiler angle="degree" eulerseq="zXy" autolimits="true" boundmass="0.1" boundinertia="0.01"/>
  <include file="features_defaults.xml"/>
  <worldbody>
    <site name="origin_mark" pos="0.1 0.2 0.3" euler="10 20 30"/>
    <body name="base" pos="0.3 -0.2 1.1" axisangle="1 2 3 40">
      <freejoint name="float"/>
      <site name="base_tip" pos="0 0 0.2" xyaxes="0 1 0 -1 0 0.3"/>
      <body name="arm" pos="0.2 0 0" euler="15 -25 35" childclass="arm">
        <joint name="shoulder_z" axis="0 0 1" pos="0 0 0.05"/>
        <joint name="shoulder_y" axis="0 1 0" pos="0.01 0 0.05" ref="12"/>
        <body name="forearm" pos="0.3 0 0" quat="0.9 0.1 -0.2 0.3">
          <joint name="elbow" class="twist" pos="0.02 0.01 0"/>
          <joint name="reach" type="slide" axis="1 1 0" ref="0.05" range="-0.1 0.2"/>
          <site name="wrist" pos="0.25 0 0" zaxis="1 0.2 -0.1"/>
          <frame pos="0.25 0.05 0" euler="0 0 90">
            <body name="hand" pos="0.05 0 0">
              <joint name="wrist_ball" type="ball" pos="-0.02 0 0" range="0 60"/>
              <site name="tool" pos="0.1 0 0" zaxis="0 0 -1"/>
              <body name="finger" pos="0.1 0 0.02" xyaxes="0 0 1 0 1 0">
                <joint name="finger_hinge" axis="0 1 0"/>
              </body>
            </body>
          </frame>
        </body>
      </body>
      <body name="leg" pos="0 -0.2 -0.3">
        <joint name="hip" class="hip" axis="1 0 0"/>
        <site name="foot" pos="0 0 -0.4"/>
      </body>
    </body>
  </worldbody>
  <equality>
    <connect name="finger_to_leg" body1="finger" body2="leg" anchor="0.05 0 0"/>
    <weld body1="hand" body2="base"/>
    <connect site1="tool" site2="foot" active="false"/>
  </equality>
</mujoco>
