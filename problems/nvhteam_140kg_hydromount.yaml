# The 139.5 kg engine of NVHteam with mount 1 a hydraulic mount, in the lumped closed form:
#   K*(w) = k_r (1 + i eta_r) + i w b_r + k_f (-w^2 m_e + i w c_e) / (k_f - w^2 m_e + i w c_e)
# along mount 1's w axis (vehicle Z). The same data as nvhteam_140kg_hydro.yaml, which keeps
# NVHteam's own form (the fluid as an extra DOF); the two agree (tests/test_dynamic.py).
#
# SOURCE
#   repo   hojjatkarami/NVHteam
#   data   Hydraulic/InputParameters.m  commit 129855e006a82bacd952b113c07633fdc436cee8
#   model  Hydraulic/stiff_cal.m        commit 129855e006a82bacd952b113c07633fdc436cee8
#          Hydraulic/BodyParameters2.m, Hydraulic/Run_Me.m (commit f012e31)
#
# RAW VALUES, AS STORED (Hydraulic/InputParameters.m, SI)
#   eng.m = 139.5; eng.I = [8.4930 -1.1870 -0.3680; -1.1870 3.5050 1.4760; -0.3680 1.4760 7.1470]
#   r_1 = [-13.5 389 203]*1e-3, r_2 = [424 -92 -175]*1e-3, r_3 = [-182 -454 -68]*1e-3 (m, from CG)
#   k_l_1 = [91 200 512.95]*1e3, k_l_2 = [29.4 12.2 28]*1e3*5, k_l_3 = [16 31.2 30]*1e3*5 (N/m)
#   hydraulic mount 1: m_m_1 = 62.8 (kg), k_m_1 = 436.95e3 (N/m), c_m_1 = 2666 (N s/m)
#   c_l_1(3) = 198 (N s/m, the main rubber's viscous damping); idle 900 rpm, max_torque 156 N m
#
# THEIR MODEL, AND OURS
#   NVHteam: a fluid mass m_m_1 joined to mount 1's engine point by k_m_1 along Z, and to ground
#   by the damper c_m_1 alone. Condensing that DOF out gives exactly the closed form above with
#   k_r = 512.95 N/mm (mount 1's w stiffness), k_f = k_m_1, m_e = m_m_1, c_e = c_m_1 and
#   b_r = c_l_1(3). The file's units: k_f in N/mm, m_e in kg, c_e and b_r in N s/mm
#   (2666 N s/m = 2.666 N s/mm; 198 N s/m = 0.198 N s/mm).
#   Characteristics (README): |K| least (the notch) at 6.76 Hz, largest loss angle 56.3 deg at
#   11.0 Hz, |K| largest (the peak) at 14.9 Hz; K*(0) = 512.95, K*(inf) = 949.9 N/mm.
#   Other damping left out, as in nvhteam_140kg_hydro.yaml: their c = 0.01 k of the other axes
#   and mounts is viscous (N s/m), not a loss factor.
#   The modes take K'(f) at each mode's own frequency (the default; modal_frequency_hz: X
#   would take K'(X)). The engine is free in all six DOFs, on ground.
name: NVHteam Hydraulic/, 139.5 kg engine, hydraulic mount 1 in the closed form
units: {length: mm, stiffness: N/mm, mass: kg, inertia: kg*m^2, angle: deg}
powertrain: engine

bodies:
  engine:
    mass: 139.5
    cg: [0, 0, 0]
    inertia: {xx: 8.493, yy: 3.505, zz: 7.147, xy: 1.187, xz: 0.368, yz: -1.476}

mounts:
  - name: m1
    connects: [engine, ground]
    position: [-13.5, 389, 203]
    stiffness: [91, 200, 512.95]       # w: the main rubber, k_r
    hydraulic: {axis: w, k_f: 436.95, m_e: 62.8, c_e: 2.666, b_r: 0.198}
  - {name: m2,    connects: [engine, ground], position: [424, -92, -175],   stiffness: [147, 61, 140]}
  - {name: m3,    connects: [engine, ground], position: [-182, -454, -68],  stiffness: [80, 156, 150]}

variants:
  6dof: {free: {engine: all}}

excitations:
  idle: {frequency_hz: 30, loads: {engine: {moment: [0, 156, 0]}}}   # 156 N m at 900 rpm, 2nd order
  # ASSUMED: their idle torque, 156 N m about Y (their TRA code's crank axis), held constant
  # from 600 to 1500 rpm, second order (20-50 Hz).
  near_idle:
    rpm: [600, 1500]
    order: 2
    torque: {amplitude: 156, about: [0, 1, 0]}

# Optimization: the decoupling of nvhteam_140kg_hydro.yaml's block (stiffness 0.5x-2x,
# positions +-20 mm, mount 1's position fixed), with the band widened to [5, 30] Hz (their
# [7, 18] is infeasible from here), and the peak force the three mounts pass to ground over
# `near_idle` as a second objective term.
optimization:
  variant: 6dof
  variables:
    - {path: mounts.m2.position,    lower: [404, -112, -195],  upper: [444, -72, -155]}
    - {path: mounts.m3.position,    lower: [-202, -474, -88],  upper: [-162, -434, -48]}
    - {path: mounts.m1.stiffness,   lower: [45.5, 100, 256.475], upper: [182, 400, 1025.9]}
    - {path: mounts.m2.stiffness,   lower: [73.5, 30.5, 70],   upper: [294, 122, 280]}
    - {path: mounts.m3.stiffness,   lower: [40, 78, 75],       upper: [160, 312, 300]}
  constraints:
    frequency_band_hz: [5, 30]
    min_separation_hz: 1.0
  objective:
    decoupling: {weight: 1.0}
    transmitted_force: {excitation: near_idle, measure: peak, weight: 1.0, points: 13}
  solver: {name: ipopt, options: {}}
