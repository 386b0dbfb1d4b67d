# 150 kg engine on three rubber mounts (rigid base): the model of hojjatkarami/NVH ("NVE Team,
# Sharif University", 1395/12/24 = March 2017), a repository separate from hojjatkarami/NVHteam
# (already converted: 122.9 / 139.5 kg engines) with its own engine and mount data.
# Converted by hand for mountopt, entered in the forms the source stores.
#
# SOURCE
#   repo   hojjatkarami/NVH
#   data   Run_Me.m       commit dbadbe00eb47f824297661e20ee7982fbbce1acd
#          (the same numbers at 8373c2340e8a786cd0021dbdf80dcc9372874b4a; m, I and the
#          mount stiffnesses also in myfun.m, run_eng_mount_optTRA.m, Derivation_Final.m @ d75633a)
#   model  Run_Me.m -> TRA_finder.m (d75633a) -> nat_freq.m (dbadbe0): eig(inv(M') K') with
#          M', K' rotated into their TRA frame; eng_mount.m (d75633a) for the load.
#   The repo stores no readable results: SavedFile.mat, f1.mat, ... and the Run_Me.pdf /
#   *.pdf publish outputs are binary (not readable here); nat_freq returns omega^2 unprinted
#   beyond MATLAB's echo. Comparison: tests/test_nvh_150kg.py, a numpy port of their own code.
#
# RAW VALUES, AS STORED (Run_Me.m, SI)
#   m = 150 (kg)
#   I = [5.8200 -0.8200 0.1900; -0.8200 3.4100 -0.2100; 0.1900 -0.2100 5.5000] (kg m^2)
#   r_1 = [-93 417.4 172.0]'*1e-3, r_2 = [-56 -433.1 116.5]'*1e-3, r_3 = [262 36.9 -68]'*1e-3 (m)
#   o_1 = [180 10 180], o_2 = [0 0 0], o_3 = [180 0 0] (deg, then *pi/180)
#   k_l_1 = diag([94.6 111.3 92.4])*1e3, k_l_2 = diag([72.8 72.8 84.4])*1e3,
#   k_l_3 = diag([203.9 41.7 82.0])*1e3 (N/m)
#   c_l_i = diag(same numbers) (N s/m, viscous); T = [0 0 0 0 T_Amp*sin(T_Freq t) 0],
#   T_Amp = 100 (comment says "N/m"; it enters the moment row: N m), T_Freq = 50 rad/s.
#   TRA_finder(I, [0 1 0]): crank axis +Y.
#
# CONVENTIONS FOUND IN THEIR CODE
#   * M = [m*eye(3) zeros(3); zeros(3) I]: I is the TENSOR (off-diagonals = minus the products
#     of inertia). Entered as {tensor: ...}, unchanged. Principal moments 3.149, 5.419, 6.163:
#     physical (triangle inequality holds), and it holds with flipped signs too, so nothing
#     but the source tells the forms apart (reading them as products moves rz/rx by 5 %).
#   * r_i are mount minus CG (K = [k kB'; Bk BkB'], B = skew(r_i)): the CG is the origin here.
#   * Run_Me.m's A (typed as symbolic entries, A(1,1) = cos(qalpha)cos(qbeta),
#     A(2,1) = cos(qbeta)sin(qalpha), A(3,1) = -sin(qbeta), ...) with [qalpha qbeta qgamma] = o
#     is A = Rz(o(1)) Ry(o(2)) Rx(o(3)), k_global = A k_local A' (A maps local -> vehicle,
#     its columns are u, v, w). NOTE: the FIRST angle is about z here, the reverse of NVHteam's
#     A(o) = Rz(o3) Ry(o2) Rx(o1) (which this repo's run_eng_mount_opt*.m also use for their
#     optimized designs). mountopt's euler_deg [a, b, c] (zyx) is A = Rz(c) Ry(b) Rx(a), so
#     euler_deg = [o(3), o(2), o(1)]: m1 [180, 10, 180], m2 [0, 0, 0], m3 [0, 0, 180].
#     For these three data the two orderings give the SAME K (o_1 is symmetric, o_3 and its
#     reverse are both diag(+-1) rotations of a diagonal k), so the ambiguity is harmless here.
#     Derivation_Final.m uses A' instead (R*X_global = X_local, then A_i = R): changes the
#     frequencies by at most 0.12 % (m1's 10 deg tilt mirrored; ku 94.6 vs kw 92.4).
#   * Units: m, N/m, kg m^2 -> mm, N/mm (x 1e3 / x 1e-3).
#   * Damping c_l (N s/m, viscous, = k/1000 numerically) has no mountopt form (constant loss
#     factors only): left out; the modal analysis is undamped in the source too.
#
# CONVERSION STEPS
#   1. positions (mm) = 1e3 * r_i, CG at [0, 0, 0]; 2. stiffness (N/mm) = k_l_i / 1e3;
#   3. orientation {euler_deg: [o(3), o(2), o(1)], sequence: zyx}; 4. inertia {tensor: I};
#   5. mounts to ground (their model is 6 DOF on a rigid base); stiffness is dynamic = static
#      (the source has a single value; no static analysis in it).
name: hojjatkarami/NVH Run_Me.m, 150 kg engine on three mounts (rigid base)
units: {length: mm, stiffness: N/mm, mass: kg, inertia: kg*m^2, angle: deg}
powertrain: {body: engine, crank_axis: [0, 1, 0]}   # TRA_finder(I, [0 1 0])

bodies:
  engine:
    mass: 150
    cg: [0, 0, 0]
    inertia:
      tensor:
        - [5.82, -0.82, 0.19]
        - [-0.82, 3.41, -0.21]
        - [0.19, -0.21, 5.50]

mounts:
  - name: m1
    connects: [engine, ground]
    position: [-93, 417.4, 172.0]
    stiffness: [94.6, 111.3, 92.4]
    orientation: {euler_deg: [180, 10, 180], sequence: zyx}   # o_1 = [180 10 180], reversed
  - name: m2
    connects: [engine, ground]
    position: [-56, -433.1, 116.5]
    stiffness: [72.8, 72.8, 84.4]
    orientation: {euler_deg: [0, 0, 0], sequence: zyx}        # o_2
  - name: m3
    connects: [engine, ground]
    position: [262, 36.9, -68]
    stiffness: [203.9, 41.7, 82.0]
    orientation: {euler_deg: [0, 0, 180], sequence: zyx}      # o_3 = [180 0 0], reversed

variants:
  6dof: {free: {engine: all}}

# The only load in the source: the crank torque of eng_mount.m, 100 N m about +Y, harmonic at
# 50 rad/s (7.958 Hz). As a static case (its amplitude, quasi-static) and as an excitation.
load_cases:
  torque_amplitude: {torque: {body: engine, moment: 100, axis: crank}}
excitations:
  crank_torque: {frequency_hz: 7.957747, loads: {engine: {moment: [0, 100, 0]}}}
