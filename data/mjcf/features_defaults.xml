<!-- Included by features.xml. -->
<mujoco>
  <default>
    <joint damping="1"/>
    <default class="arm">
      <joint range="-90 90"/>
      <default class="twist">
        <joint axis="1 0 0" range="-30 120"/>
      </default>
    </default>
    <default class="hip">
      <joint type="hinge" pos="0 0 0.05" range="-45 45" limited="true"/>
    </default>
  </default>
</mujoco>
