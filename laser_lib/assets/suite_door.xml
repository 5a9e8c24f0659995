<?xml version="1.0" encoding="utf-8"?>
<!-- The paper suite's door (StanfordVL/Lasersuite, robosuite/models/assets/objects/door_small.xml) rewritten
     in robosuite 1.5's object layout (bodies object/frame/door/latch, joint hinge, site handle, placement
     sites), so that robosuite 1.5's Door env loads it in place of its own smaller door. Same geometry,
     masses and hinge as the suite's: a 0.5 m panel (box + two edge cylinders) of 10.43 kg hinged 0.06 m
     past its edge, and a vertical handle bar (radius 9 mm) standing 0.15 m off the panel, 0.46 m from the
     hinge along the panel. Damping and frictionloss are set again by laser_lib.paper_tasks.PaperDoor. -->
<mujoco model="suite_door">
  <asset>
    <material name="SuiteWood" rgba="0.45 0.30 0.18 1" specular="0.4" shininess="0.1"/>
    <material name="SuiteMetal" rgba="0.8 0.8 0.8 1" specular="1" shininess="0.3"/>
  </asset>
  <worldbody>
    <body>
      <body name="object">
        <body name="frame" pos="-0.075 0 0" quat="0.707388 0 0 -0.706825">
          <inertial pos="0.29 0 0" quat="0.5 0.5 0.5 0.5" mass="7.85398" diaginertia="0.923301 0.764585 0.168533"/>
          <geom size="0.05 0.27" pos="0.6 0 0" type="cylinder" rgba="0.6 0.1 0.1 1" group="0" name="r_frame"/>
          <geom size="0.05 0.27" pos="-0.02 0 0" type="cylinder" rgba="0.6 0.1 0.1 1" group="0" name="l_frame"/>
          <body name="door" pos="0.29 0 0">
            <inertial pos="0.0296816 -0.00152345 0" quat="0.701072 0 0 0.713091" mass="10.43455" diaginertia="0.0913751 0.0521615 0.043714"/>
            <joint name="hinge" pos="0.31 0 0" axis="0 0 1" range="0 3.14" limited="true" damping="10" frictionloss="10"/>
            <geom size="0.2 0.05 0.25" type="box" friction="1 1 1" group="0" name="panel" material="SuiteWood"/>
            <geom size="0.05 0.25" pos="0.2 0 0" type="cylinder" group="0" name="panel_edge_hinge" material="SuiteWood"/>
            <geom size="0.05 0.25" pos="-0.2 0 0" type="cylinder" group="0" name="panel_edge_free" material="SuiteWood"/>
            <body name="latch" pos="-0.15 0 -0.025">
              <inertial pos="-0.017762 0.0138544 0" quat="0.365653 0.605347 -0.36522 0.605365" mass="0.1" diaginertia="0.0483771 0.0410001 0.0111013"/>
              <!-- the arm from the panel to the bar (axis along -y) and the bar itself (vertical) -->
              <geom size="0.01 0.15" pos="0 0 0.07" quat="0.707388 0.706825 0 0" type="cylinder" group="0" name="handle_base" material="SuiteMetal"/>
              <geom size="0.009 0.08" pos="0 -0.15 0.05" quat="0.707388 0 0 0.706825" type="capsule" group="0" name="handle" material="SuiteMetal"/>
              <site name="handle" pos="0 -0.15 0.1" size="0.02" rgba="0 0 1 0"/>
            </body>
          </body>
        </body>
      </body>
      <site name="bottom_site" pos="0 0 -0.27" rgba="0 0 0 0" size="0.005"/>
      <site name="top_site" pos="0 0 0.27" rgba="0 0 0 0" size="0.005"/>
      <site name="horizontal_radius_site" pos="0.3 0 0" rgba="0 0 0 0" size="0.1"/>
    </body>
  </worldbody>
</mujoco>
