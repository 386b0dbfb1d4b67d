# The 139.5 kg engine of NVHteam with mount 1 replaced by a hydraulic mount (rubber part plus
# a fluid-mass DOF): NVHteam's Hydraulic/ folder. Converted by hand for mountopt.
#
# SOURCE
#   repo   hojjatkarami/NVHteam
#   data   Hydraulic/InputParameters.m  commit 129855e006a82bacd952b113c07633fdc436cee8
#   model  Hydraulic/stiff_cal.m        commit 129855e006a82bacd952b113c07633fdc436cee8
#          Hydraulic/Run_Me.m           commit f012e31e4e0a2cec2acb9d4ee96734dc39c29558
#          Hydraulic/NF_Calculator.m, KEF_cal.m  commit 129855e006a82bacd952b113c07633fdc436cee8
#          Hydraulic/nlcn.m, ParameterBounds.m   commit f012e31e4e0a2cec2acb9d4ee96734dc39c29558
#
# RAW VALUES, AS STORED (Hydraulic/InputParameters.m, SI)
#   eng.m = 139.5; eng.I = [8.4930 -1.1870 -0.3680; -1.1870 3.5050 1.4760; -0.3680 1.4760 7.1470]
#   r_1 = [-13.5 389 203]*1e-3, r_2 = [424 -92 -175]*1e-3, r_3 = [-182 -454 -68]*1e-3 (m, from CG)
#   o_1 = o_2 = o_3 = [0 0 0]
#   k_l_1 = [91 200 512.95]*1e3, k_l_2 = [29.4 12.2 28]*1e3*5, k_l_3 = [16 31.2 30]*1e3*5 (N/m)
#   hydraulic mount 1: m_m_1 = 62.8 (kg), k_m_1 = 436.95e3 (N/m), c_m_1 = 2666 (N s/m)
#   c_l_i = 0.01*k_l_i, c_l_1(3) = 198 (viscous); idle 900 rpm, max_torque 156 N m
#
# THEIR HYDROMOUNT MODEL (Hydraulic/stiff_cal.m, Run_Me.m)
#   k_l_1(3,3) = 512.95e3 + k_m_1;  K_bar = -[eye(3); B_1]*A_1*[0;0;k_m_1];
#   K_e = [K, K_bar; K_bar', k_m_1];  M_e = [M, 0; 0, m_m_1];  C_e = [C, 0; 0, c_m_1]
#   i.e. a fluid mass x_m joined to the engine's mount-1 point by k_m_1 along the mount's w axis
#   (energy k_m/2 (w_engine - x_m)^2), and to ground only through the damper c_m_1.
#   Their natural frequencies (f_nat_init = NF_Calculator(K_e(1:6,1:6), M)) are the 6-DOF
#   ones with x_m HELD: mount 1 then has 512.95 + 436.95 = 949.9 N/mm along w.
#
# CONVERSION STEPS
#   1. engine as in nvhteam_140kg_vehicle.yaml, but on ground, with the CG at the origin
#      (their r_i are relative to the CG): mounts at r_i in mm.
#   2. m1 (rubber part) = [91, 200, 512.95] N/mm engine-ground.
#   3. fluid mass = body `fluid` (62.8 kg) at mount 1's point, free in z only (mount 1's w axis
#      is Z, o_1 = 0); element `track` engine-fluid, stiffness [0, 0, 436.95] N/mm.
#      Its inertia {1, 1, 1} is a PLACEHOLDER (its rotations are always held).
#   4. variant 6dof holds the fluid (= their NF_Calculator: 949.9 N/mm at mount 1);
#      variant 7dof frees it (their M_e, K_e, undamped).
#   5. damping left out: the fluid damper c_m_1 goes to ground (viscous); mountopt has only
#      loss factors on elements. Undamped 7-DOF modes are still well defined.
name: NVHteam Hydraulic/, 139.5 kg engine, hydraulic mount 1 with a fluid-mass DOF
units: {length: mm, stiffness: N/mm, mass: kg, inertia: kg*m^2, angle: deg}
powertrain: engine

bodies:
  engine:
    mass: 139.5
    cg: [0, 0, 0]
    inertia: {xx: 8.493, yy: 3.505, zz: 7.147, xy: 1.187, xz: 0.368, yz: -1.476}
  fluid:
    mass: 62.8
    cg: [-13.5, 389, 203]
    inertia: {xx: 1, yy: 1, zz: 1}     # PLACEHOLDER: only z is ever free

mounts:
  - {name: m1,    connects: [engine, ground], position: [-13.5, 389, 203],  stiffness: [91, 200, 512.95]}
  - {name: track, connects: [engine, fluid],  position: [-13.5, 389, 203],  stiffness: [0, 0, 436.95]}
  - {name: m2,    connects: [engine, ground], position: [424, -92, -175],   stiffness: [147, 61, 140]}
  - {name: m3,    connects: [engine, ground], position: [-182, -454, -68],  stiffness: [80, 156, 150]}

variants:
  6dof: {free: {engine: all}}                   # fluid held: their f_nat_init
  7dof: {free: {engine: all, fluid: [z]}}       # their M_e, K_e

excitations:
  idle: {frequency_hz: 30, loads: {engine: {moment: [0, 156, 0]}}}   # 156 N m at 900 rpm, 2nd order

# Optimization: their frequency constraints are on the 6-DOF (fluid-held) model (nlcn.m).
# Stiffness 0.5x-2x of nominal for every rubber axis and for the track stiffness k_m (their
# own k_m bounds: 200-600 N/mm); positions +-20 mm (m1 and the track move together only if
# both are listed: we leave mount 1's position fixed so the fluid stays attached at its CG).
# Band [7, 18] Hz from their per-DOF bounds (Hydraulic/Run_Me.m: x, y 7-100, z 9-11,
# rx 11-14, ry 11-14, rz 0-18); separation 1.0 Hz assumed.
optimization:
  variant: 6dof
  variables:
    - {path: mounts.m2.position,    lower: [404, -112, -195],  upper: [444, -72, -155]}
    - {path: mounts.m3.position,    lower: [-202, -474, -88],  upper: [-162, -434, -48]}
    - {path: mounts.m1.stiffness,   lower: [45.5, 100, 256.475], upper: [182, 400, 1025.9]}
    - {path: mounts.track.stiffness.w, lower: 218.475, upper: 873.9}
    - {path: mounts.m2.stiffness,   lower: [73.5, 30.5, 70],   upper: [294, 122, 280]}
    - {path: mounts.m3.stiffness,   lower: [40, 78, 75],       upper: [160, 312, 300]}
  constraints:
    frequency_band_hz: [7, 18]
    min_separation_hz: 1.0
  objective:
    decoupling: {weight: 1.0}
    body_response: {weight: 0.0}
  solver: {name: ipopt, options: {}}
