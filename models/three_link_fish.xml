<!-- A three-link fish (docs/science.md section 3): head, mid and tail links in a row, joined by two
     actuated hinges, swimming in the plane by its own undulation. Units: body length L = 1
     (three links of L/3), fluid and body density 1 (neutrally buoyant; gravity off), so the
     mass of the body is its volume.

     The fluid forces are not MuJoCo's: opt.density and opt.viscosity are 0 here and
     trailtrack (swimmer/fish.py) evaluates MuJoCo's ellipsoid formulas on each link's velocity
     relative to the local water velocity sampled from the flow field, and applies them
     through xfrc_applied before every physics step. The fluidshape and fluidcoef attributes
     below only compile the per-geom coefficients (geom_fluid) that those formulas read.

     Filled in at load time (models/__init__.py): the sensor sites (sensor_0, ... on the mid
     link's axis, at their body offsets), the floor (the flow domain) and the source marker. -->
<mujoco model="three_link_fish">
  <compiler angle="radian"/>
  <option timestep="0.002" gravity="0 0 0" density="0" viscosity="0" integrator="implicitfast">
    <flag contact="disable"/>
  </option>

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
    <material name="skin" rgba="0.85 0.60 0.35 1"/>
    <material name="fin" rgba="0.75 0.45 0.25 1"/>
    <material name="sensor" rgba="0.95 0.20 0.20 1"/>
    <material name="source" rgba="0.20 0.90 0.30 1"/>
  </asset>

  <default>
    <geom contype="0" conaffinity="0" group="1" density="1" fluidshape="ellipsoid"
          fluidcoef="0.5 0.25 1.5 1.0 1.0" material="skin"/>
    <site type="sphere" size="0.04" material="sensor" group="2"/>
    <default class="spine">
      <joint type="hinge" axis="0 0 1" range="-1.2 1.2" limited="true" damping="0.0005"
             armature="1e-5"/>
    </default>
    <!-- servos: with kp 0.2 the links follow a 2-per-unit-time gait to within a few per cent
         (kp 0.02 reaches only half the target amplitude against the water) -->
    <position kp="0.2" dampratio="1" ctrlrange="-1.2 1.2" ctrllimited="true"/>
  </default>

  <worldbody>
    <light name="sun" pos="0 0 30" dir="0 0 -1" directional="true" castshadow="false"/>
    <geom name="floor" type="plane" pos="-8 0 -0.1" size="16 8 0.1" material="flow" group="0"
          fluidshape="none" density="0"/>
    <site name="source" type="cylinder" pos="0 0 0" size="0.08 0.02" material="source"/>
    <camera name="overview" mode="fixed" pos="-8 0 24" xyaxes="1 0 0 0 1 0" fovy="45"/>

    <body name="mid">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <joint name="heading" type="hinge" axis="0 0 1"/>
      <camera name="tracking" mode="trackcom" pos="0 0 9" xyaxes="1 0 0 0 1 0" fovy="45"/>
      <geom name="mid" type="ellipsoid" size="0.1667 0.06 0.05"/>
      <body name="head" pos="0.1667 0 0">
        <joint name="neck" class="spine"/>
        <geom name="head" type="ellipsoid" pos="0.1667 0 0" size="0.1667 0.055 0.05"/>
        <site name="head" pos="0.3333 0 0.05"/>
      </body>
      <!-- the waist turns about -z, so that on both joints a positive angle bends the body to
           the left (positive curvature) and a tail-lagging wave is a phase lag on the waist -->
      <body name="tail" pos="-0.1667 0 0">
        <joint name="waist" class="spine" axis="0 0 -1"/>
        <geom name="tail" type="ellipsoid" pos="-0.1667 0 0" size="0.1667 0.045 0.04"
              material="fin"/>
        <site name="tail" pos="-0.3333 0 0.05"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="neck" joint="neck"/>
    <position name="waist" joint="waist"/>
  </actuator>
</mujoco>
