<!-- The kinematic unicycle of docs/science.md section 3: a planar body that swims at constant speed V and
     turns at a rate |a| <= Omega. It is not pushed by the flow, so nothing here is dynamic: the
     task sets the pose each decision step from trailtrack's exact arc (swimmer/unicycle.py, the
     same code the batched evaluator runs) and MuJoCo supplies the frames of the sensor sites and
     the pictures. Units: body length L = 1, free-stream speed U = 1.

     Filled in at load time (models/__init__.py): the timestep (the decision step), the sensor
     sites (one per sensor, at its body offset), the floor (the flow domain) and the source marker. -->
<mujoco model="unicycle">
  <compiler angle="radian"/>
  <option timestep="0.05" gravity="0 0 0" density="0" viscosity="0" integrator="Euler"/>

  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.3 0.3 0.3" specular="0 0 0"/>
  </visual>

  <asset>
    <!-- the floor spans the flow domain once; rollouts paint the field into this texture -->
    <texture name="flow" type="2d" builtin="flat" width="512" height="256"
             rgb1="0.10 0.20 0.30"/>
    <material name="flow" texture="flow" texrepeat="1 1" texuniform="false" reflectance="0"/>
    <material name="body" rgba="0.85 0.60 0.35 1"/>
    <material name="sensor" rgba="0.95 0.20 0.20 1"/>
    <material name="source" rgba="0.20 0.90 0.30 1"/>
  </asset>

  <default>
    <geom contype="0" conaffinity="0" group="1"/>
    <site type="sphere" size="0.05" material="sensor" group="2"/>
    <joint limited="false" damping="0" armature="0"/>
  </default>

  <worldbody>
    <light name="sun" pos="0 0 30" dir="0 0 -1" directional="true" castshadow="false"/>
    <geom name="floor" type="plane" pos="-8 0 -0.05" size="16 8 0.1" material="flow" group="0"/>
    <site name="source" type="cylinder" pos="0 0 0" size="0.08 0.02" material="source"/>
    <camera name="overview" mode="fixed" pos="-8 0 24" xyaxes="1 0 0 0 1 0" fovy="45"/>

    <body name="unicycle">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <joint name="heading" type="hinge" axis="0 0 1"/>
      <!-- a top-down view that follows the swimmer without turning with it -->
      <camera name="tracking" mode="trackcom" pos="0 0 9" xyaxes="1 0 0 0 1 0" fovy="45"/>
      <geom name="body" type="ellipsoid" size="0.5 0.1 0.05" mass="1" material="body"/>
      <geom name="nose" type="sphere" pos="0.45 0 0.03" size="0.04" mass="0.01" material="body"/>
    </body>
  </worldbody>
</mujoco>
