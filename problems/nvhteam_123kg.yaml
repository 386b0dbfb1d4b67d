# 122.922 kg engine on three rubber mounts, two of them rotated: the "InputParameters.m" of
# the NVHteam MATLAB engine-mount optimizer (TRA / transmitted force / acceleration ratio).
# Converted by hand for mountopt.
#
# SOURCE
#   repo   hojjatkarami/NVHteam
#   data   InputParameters.m   commit 513c50408905033bc83be61a1a6317d062d4f3f0
#   model  stiff_cal.m         commit 00d69af420e626115c0aee33943c50fe637369ea (also 1f46cae)
#          NF_Calculator.m     commit 00d69af420e626115c0aee33943c50fe637369ea
#          KEF_cal.m           commit f32b2fbf94ad7d08a1a21c4862ea212fa676ef92
#          nlcn.m              commit 00d69af420e626115c0aee33943c50fe637369ea
#          main/Run_Me.m       commit 515b4690ebda1d4081741127ed1cd159e93a7bd8 (frequency bands)
#
# RAW VALUES, AS STORED (InputParameters.m; MATLAB, SI after their *1e-3 / *1e3 factors)
#   eng.m = 122.922 (kg)
#   eng.I = [5.163 0.301 -0.3680; 0.301 3.458 0.222; -0.3680 0.222 4.431]  (kg m^2, TENSOR)
#   r_i = P_i*1e-3 - [807.342 153.998 312.416]'*1e-3   (mount minus engine CG, m), with
#     P_1 = [900 476.267 440.66], P_2 = [1133 -182.685 57], P_3 = [619.09 -122 116.167] (mm)
#   o_1 = [0 0 90], o_2 = [0 0 0], o_3 = [0 -10 0] (deg)
#   k_l_1 = [18.2 40 31]*1e3*5, k_l_2 = [29.4 12.2 28]*1e3*5, k_l_3 = [16 31.2 30]*1e3*5 (N/m)
#   eta = 0.01; c_l_i = eta*k_l_i  (VISCOUS damping N s/m, i.e. c = 0.01 s * k; not a loss factor)
#   eng.idle_speed = 1000 (rpm), eng.max_torque = 70 (N m, applied about the engine Y axis)
#
# CONVENTIONS FOUND IN THEIR CODE
#   * M = [m*eye(3) 0; 0 eng.I]: eng.I is used AS the tensor (off-diagonals = -products).
#   * stiff_cal.m: B_i = skew(r_i) = [r]x; K_i = [k, k B'; B k, B k B'] with k = A k_l A',
#     i.e. mount deflection = u + theta x r (the same rigid-body kinematics as mountopt).
#   * A(o) = Rz(o(3)) * Ry(o(2)) * Rx(o(1)) written out element by element (a Z-Y-X Euler /
#     yaw-pitch-roll matrix: intrinsic z, y', x'' = extrinsic X, Y, Z), o = [o(1) o(2) o(3)]
#     = [about X, about Y, about Z]. k_global = A k_local A', so A maps LOCAL -> GLOBAL and its
#     COLUMNS are the mount's u, v, w axes in vehicle coordinates.
#   * nlcn.m computes the gravity sag with K/1.5, so k_l are DYNAMIC stiffnesses
#     (dynamic/static = 1.5), the ones the modal analysis uses.
#   * KEF_cal.m: energy = u .* (M u) / (u' M u): the full-M energy that mountopt uses.
#
# CONVERSION STEPS
#   1. products of inertia = -(tensor off-diagonals): xy = -0.301, xz = +0.368, yz = -0.222.
#   2. positions: their r is relative to the CG, so we keep their CAD-frame numbers: cg =
#      [807.342, 153.998, 312.416] mm and the mounts at P_i (r_i = P_i - cg exactly).
#   3. stiffness N/m -> N/mm: /1000: [91, 200, 155], [147, 61, 140], [80, 156, 150].
#   4. orientation rows = arccos of the COLUMNS of A(o) (= rows of mountopt's T = A'):
#      mount 1, A = Rz(90):  u = +Y, v = -X, w = Z -> u [90, 0, 90], v [180, 90, 90], w [90, 90, 0]
#      mount 2, A = I
#      mount 3, A = Ry(-10): u = (cos10, 0, sin10), w = (-sin10, 0, cos10)
#                            -> u [10, 90, 80], v [90, 0, 90], w [100, 90, 10]
#   5. damping left out: theirs is viscous c = 0.01 s * k (equivalent loss factor 0.01*omega,
#      frequency dependent), which mountopt's constant loss factor cannot represent.
#   6. engine on ground (their NF_Calculator / TRA / TF studies are 6 DOF). The same file also
#      has a 13-DOF vehicle (see nvhteam_140kg_vehicle.yaml) which is not converted here.
name: NVHteam InputParameters.m, 122.9 kg engine on three mounts (rigid base)
units: {length: mm, stiffness: N/mm, mass: kg, inertia: kg*m^2, angle: deg}
# Crank axis: the source applies its idle torque `eng.max_torque` about the engine Y axis.
powertrain: {body: engine, crank_axis: [0, 1, 0]}
# nlcn.m computes the gravity sag with K_e / 1.5: dynamic over static stiffness 1.5.
stiffness_ratio: {dynamic_to_static: 1.5}
# nlcn.m's load: the engine's weight, m * 9.81 N along Z (mountopt uses g = 9.80665 m/s^2 and
# gravity downward, -Z; their sag is the absolute value). Their limits on the resulting CG
# motion, [25, 10, 15] mm and [1.5, 4, 1.5] deg, bound the CG, not the mounts: `mountopt
# static` prints the CG motion beside each mount's deflection.
load_cases:
  gravity: {gravity: [0, 0, -1]}

bodies:
  engine:
    mass: 122.922
    cg: [807.342, 153.998, 312.416]
    inertia: {xx: 5.163, yy: 3.458, zz: 4.431, xy: -0.301, xz: 0.368, yz: -0.222}

mounts:
  - name: m1
    connects: [engine, ground]
    position: [900, 476.267, 440.66]
    stiffness: [91, 200, 155]
    orientation: {u: [90, 0, 90], v: [180, 90, 90], w: [90, 90, 0]}      # o_1 = [0 0 90]
  - name: m2
    connects: [engine, ground]
    position: [1133, -182.685, 57]
    stiffness: [147, 61, 140]                                            # o_2 = [0 0 0]
  - name: m3
    connects: [engine, ground]
    position: [619.09, -122, 116.167]
    stiffness: [80, 156, 150]
    orientation: {u: [10, 90, 80], v: [90, 0, 90], w: [100, 90, 10]}     # o_3 = [0 -10 0]

variants:
  6dof: {free: {engine: all}}

# The source saves results only in binary .mat files (SavedResults/), not readable here: no
# reference values. See README.md for a port of their own code.

excitations:
  # From the source: Fhat = [0;0;0;0;eng.max_torque;0] at omega = idle_speed*pi/15, i.e. a
  # 70 N m moment about Y at 1000 rpm * 2 / 60 = 33.33 Hz (second order of a four-stroke I4).
  idle: {frequency_hz: 33.333333, loads: {engine: {moment: [0, 70, 0]}}}

# Optimization: stiffness 0.5x-2x of nominal on every axis, positions +-20 mm.
# Band: the source bounds each mode by its dominant DOF (main/Run_Me.m): x, y 7-100 Hz,
# z 9-11, rx 11-14, ry 11-14, rz 0-18 Hz. mountopt has one band; we use [7, 18] Hz, the span
# of their finite bounds (x/y's 100 Hz ceiling is no real limit). No separation in the source:
# 1.0 Hz assumed. Their other constraints (every decoupling >= 95 %, gravity sag with K/1.5
# <= [25, 10, 15] mm and [1.5, 4, 1.5] deg at the CG) have no mountopt equivalent (the
# `gravity` load case above gives the sag; `limits` bound mounts, not the CG).
optimization:
  variant: 6dof
  variables:
    - {path: mounts.m1.position,  lower: [880, 456.267, 420.66],  upper: [920, 496.267, 460.66]}
    - {path: mounts.m2.position,  lower: [1113, -202.685, 37],    upper: [1153, -162.685, 77]}
    - {path: mounts.m3.position,  lower: [599.09, -142, 96.167],  upper: [639.09, -102, 136.167]}
    - {path: mounts.m1.stiffness, lower: [45.5, 100, 77.5],       upper: [182, 400, 310]}
    - {path: mounts.m2.stiffness, lower: [73.5, 30.5, 70],        upper: [294, 122, 280]}
    - {path: mounts.m3.stiffness, lower: [40, 78, 75],            upper: [160, 312, 300]}
  constraints:
    frequency_band_hz: [7, 18]
    min_separation_hz: 1.0
  objective:
    decoupling: {weight: 1.0}
    body_response: {weight: 0.0}
  solver: {options: {}}   # the default: transcription reduced, name sqp
