<!--
  hicjax scene: a Franka Emika Panda with a wrist F/T sensor and an ultrasound probe, a patient whose
  neck can be moved, and the two hands of a doctor.  Written for hicjax; no mesh or file is loaded.

  Sources of the numbers
  [K] Franka Control Interface documentation, "Robot and interface specifications": modified
      Denavit-Hartenberg parameters (Craig's convention), joint limits, torque limits, 1 kHz control rate.
      a/d [m]:  d1 0.333, d3 0.316, a4 0.0825, a5 -0.0825, d5 0.384, a7 0.088, flange d 0.107.
      alpha_(i-1) [rad]: 0, -pi/2, pi/2, pi/2, -pi/2, pi/2, pi/2, 0 (flange).
      With Craig's convention the body of link i sits at pos = (a_(i-1), 0, 0) + RotX(alpha_(i-1)) (0, 0, d_i)
      and quat = RotX(alpha_(i-1)); its hinge turns about its own z axis.
  [G] C. Gaz, M. Cognetti, A. Oliva, P. Robuffo Giordano, A. De Luca, "Dynamic Identification of the
      Franka Emika Panda Robot With Retrieval of Feasible Parameters Using Penalty-Based Optimization",
      IEEE RA-L 4(4), 2019; as published in franka_ros, franka_description/robots/common/inertial.yaml:
      mass [kg], centre of mass [m] and inertia about the centre of mass [kg m^2], in the link (DH) frames.
  [H] hicjax's own choices, documented where they are made (armature, damping, capsules, probe, patient,
      doctor, contact).
-->
<mujoco model="hicjax_ultrasound">
  <compiler angle="radian" autolimits="true"/>

  <!-- [K] 1 kHz.  [H] Newton solver: the scene has no MuJoCo contact (the probe-neck contact and the hands'
       touches are forces hicjax computes and applies), so its constraints are the arm's joint limits, for which
       one Newton step is nearly exact (tests/test_scene.py compares it with native MuJoCo).  iterations=1 also keeps the step free of while_loops, which reverse-mode
       autodiff through mjx.step needs (docs/design.md §8). -->
  <option timestep="0.001" integrator="implicitfast" solver="Newton" iterations="1" ls_iterations="4"
          gravity="0 0 -9.81">
    <flag warmstart="disable" eulerdamp="disable"/>
  </option>

  <default>
    <!-- [H] every geom is contact-free: the scene's contacts are forces hicjax computes (the neck's tissue, the hands). -->
    <geom contype="0" conaffinity="0" rgba="0.9 0.9 0.92 1"/>
    <!-- [H] modest viscous damping [N m s/rad] and reflected rotor inertia (armature) [kg m^2]: not identified
         values, they keep the light wrist well-conditioned at 1 kHz and are part of M(q) the controller uses. -->
    <joint type="hinge" axis="0 0 1" damping="0.5" armature="0.1"/>
    <default class="wrist">
      <joint damping="0.2" armature="0.05"/>
    </default>
    <!-- [K] torque motors, limits 87 N m (joints 1-4) and 12 N m (joints 5-7); gear 1 so ctrl is in N m. -->
    <motor ctrllimited="true" ctrlrange="-87 87"/>
    <default class="wrist_motor">
      <motor ctrlrange="-12 12"/>
    </default>
    <default class="link">
      <geom type="capsule" rgba="0.95 0.95 0.95 1"/>
    </default>
  </default>

  <worldbody>
    <light pos="0.5 -1 2" dir="-0.2 0.5 -1"/>
    <geom name="floor" type="plane" size="2 2 0.05" rgba="0.3 0.3 0.35 1"/>
    <!-- [H] link0 is fixed to the world; a capsule stands for it (visual only). -->
    <geom name="link0" class="link" fromto="0 0 0 0 0 0.14" size="0.07"/>

    <!-- [K] joint limits q_min..q_max [rad]. -->
    <body name="link1" pos="0 0 0.333">
      <inertial pos="0.003875 0.002081 -0.04762" mass="4.970684"
                fullinertia="0.70337 0.70661 0.0091170 -0.00013900 0.0067720 0.019169"/>
      <joint name="joint1" range="-2.8973 2.8973"/>
      <geom name="link1_geom" class="link" fromto="0 0 -0.19 0 0 0" size="0.065"/>
      <body name="link2" quat="0.70710678 -0.70710678 0 0">
        <inertial pos="-0.003141 -0.02872 0.003495" mass="0.646926"
                  fullinertia="0.0079620 0.028110 0.025995 -0.0039250 0.010254 0.00070400"/>
        <joint name="joint2" range="-1.7628 1.7628"/>
        <geom name="link2_geom" class="link" fromto="0 0 0 0 -0.22 0" size="0.065"/>
        <body name="link3" pos="0 -0.316 0" quat="0.70710678 0.70710678 0 0">
          <inertial pos="0.027518 0.039252 -0.066502" mass="3.228604"
                    fullinertia="0.037242 0.036155 0.010830 -0.0047610 -0.011396 -0.012805"/>
          <joint name="joint3" range="-2.8973 2.8973"/>
          <geom name="link3_geom" class="link" fromto="0 0 -0.10 0.0825 0 0" size="0.06"/>
          <body name="link4" pos="0.0825 0 0" quat="0.70710678 0.70710678 0 0">
            <inertial pos="-0.05317 0.104419 0.027454" mass="3.587895"
                      fullinertia="0.025853 0.019552 0.028323 0.0077960 -0.0013320 0.0086410"/>
            <joint name="joint4" range="-3.0718 -0.0698"/>
            <geom name="link4_geom" class="link" fromto="0 0 0 -0.0825 0.12 0" size="0.06"/>
            <body name="link5" pos="-0.0825 0.384 0" quat="0.70710678 -0.70710678 0 0">
              <inertial pos="-0.011953 0.041065 -0.038437" mass="1.225946"
                        fullinertia="0.035549 0.029474 0.0086270 -0.0021170 -0.0040370 0.00022900"/>
              <joint name="joint5" class="wrist" range="-2.8973 2.8973"/>
              <geom name="link5_geom" class="link" fromto="0 0 -0.25 0 0.06 -0.02" size="0.055"/>
              <body name="link6" quat="0.70710678 0.70710678 0 0">
                <inertial pos="0.060149 -0.014117 -0.010517" mass="1.666555"
                          fullinertia="0.0019640 0.0043540 0.0054330 0.00010900 -0.0011580 0.00034100"/>
                <joint name="joint6" class="wrist" range="-0.0175 3.7525"/>
                <geom name="link6_geom" class="link" fromto="0 0 0 0.088 0 0" size="0.05"/>
                <body name="link7" pos="0.088 0 0" quat="0.70710678 0.70710678 0 0">
                  <inertial pos="0.010517 -0.004252 0.061597" mass="0.735522"
                            fullinertia="0.012516 0.010027 0.0048150 -0.00042800 -0.0011960 -0.00074100"/>
                  <joint name="joint7" class="wrist" range="-2.8973 2.8973"/>
                  <geom name="link7_geom" class="link" fromto="0 0 -0.03 0 0 0.09" size="0.045"/>
                  <!-- [K] flange at d = 0.107 m.  [H] the probe hangs from the F/T sensor at the flange, a
                       separate body so that MuJoCo's force/torque sensors measure the wrench between flange
                       and probe.  Mass 0.25 kg (sensor adapter + linear probe), centre 4 cm out. -->
                  <body name="probe" pos="0 0 0.107">
                    <inertial pos="0 0 0.04" mass="0.25" diaginertia="2.5e-4 2.5e-4 5e-5"/>
                    <site name="ft_site" size="0.01" rgba="1 0.5 0 1"/>
                    <geom name="probe_body" type="box" pos="0 0 0.04" size="0.02 0.012 0.035"
                          rgba="0.2 0.4 0.8 1"/>
                    <!-- the contact geom: a capsule whose tip is the TCP, 0.10 m beyond the flange. -->
                    <geom name="probe_tip" type="capsule" fromto="0 0 0.05 0 0 0.088" size="0.012"
                          rgba="0.3 0.6 0.9 1"/>
                    <site name="tcp" pos="0 0 0.10" size="0.005" rgba="1 0 0 1"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>

    <!-- [H] the patient, lying supine in front of the robot, head toward +y; a mocap body so scenarios
         can sway, lean and turn it.  Its frame is the neck frame of the paper: x along the neck axis
         (toward the head), z up, so a_p's cylinder is x in [x_bottom, x_top], radius sqrt(y^2 + z^2). -->
    <body name="patient" mocap="true" pos="0.5 0 0.20" quat="0.70710678 0 0 0.70710678">
      <site name="neck_frame" size="0.01" rgba="0 1 0 1"/>
      <geom name="head" type="sphere" pos="0.16 0 0.02" size="0.10" rgba="0.95 0.75 0.65 1"/>
      <geom name="torso" type="box" pos="-0.30 0 -0.02" size="0.22 0.17 0.09" rgba="0.4 0.6 0.5 1"/>
    </body>
    <!-- [H] the neck: a capsule of radius 5.5 cm along the neck frame's x axis, a mocap body of its own that hicjax
         moves with the patient's motion each step (MJX moves a mocap body but not the bodies below it, native
         MuJoCo does: tests/test_scene.py, so the neck is not a child of the patient).  It has no MuJoCo contact:
         the neck's soft tissue is the probe-neck contact itself (hicjax/sim/tissue.py), a spring-damper of
         1000 N/m and 10 N s/m (scenario.neck_damping) along the contact's normal with the gel's friction (0.2), so a quasi-static 10 N
         push indents it by 10 mm (soft-tissue indentation of the neck under an ultrasound probe is of this
         order; the design asks 5-15 mm at 10 N, tests/test_scene.py measures it).  hicjax computes the force from
         the two capsules and applies it to the probe; the neck's xfrc_applied holds its reaction, the force on
         the neck (a mocap body: it moves nothing).  Until 2026-12-25 the tissue was a 0.05 kg mass on slide-joint
         springs behind MuJoCo's stiff contact, which parted for single cycles while the neck moved under the
         pressed probe (docs/design.md §7). -->
    <body name="neck" mocap="true" pos="0.5 0 0.20" quat="0.70710678 0 0 0.70710678">
      <geom name="neck" type="capsule" fromto="-0.06 0 0 0.06 0 0" size="0.055" rgba="0.95 0.75 0.65 1"/>
    </body>

    <!-- [H] the doctor's hands: mocap spheres of radius 4 cm, parked far away until a scenario moves them.
         They act on the robot through explicit couplings whose forces hicjax computes and reports
         (hicjax/sim/humans.py): a spring-damper to the probe while grasping, and a penalty spring (the
         hand's soft tissue, 2000 N/m) against the link capsules when they touch.  No MuJoCo contact
         pair is given to them: it would count the same force twice, and a mocap body pressing into a
         link through MuJoCo's soft constraint has a stiffness that depends on the arm's inertia. -->
    <body name="hand_left" mocap="true" pos="0.0 -1.2 0.3">
      <geom name="hand_left" type="sphere" size="0.04" rgba="0.8 0.6 0.5 1"/>
    </body>
    <body name="hand_right" mocap="true" pos="0.0 1.2 0.3">
      <geom name="hand_right" type="sphere" size="0.04" rgba="0.8 0.6 0.5 1"/>
    </body>
  </worldbody>


  <actuator>
    <motor name="tau1" joint="joint1"/>
    <motor name="tau2" joint="joint2"/>
    <motor name="tau3" joint="joint3"/>
    <motor name="tau4" joint="joint4"/>
    <motor name="tau5" joint="joint5" class="wrist_motor"/>
    <motor name="tau6" joint="joint6" class="wrist_motor"/>
    <motor name="tau7" joint="joint7" class="wrist_motor"/>
  </actuator>

  <sensor>
    <!-- the wrist F/T sensor: wrench of the flange on the probe, in the ft_site frame [N], [N m]. -->
    <force name="ft_force" site="ft_site"/>
    <torque name="ft_torque" site="ft_site"/>
  </sensor>

  <keyframe>
    <!-- [H] TCP 4.5 cm above the top of the neck at (0.5, 0, 0.30) m, probe z axis pointing down, q1 = 0. -->
    <key name="home" qpos="0 -0.1061 0 -2.2775 0 2.1714 0"/>
  </keyframe>
</mujoco>
