# Transverse engine (110.5 kg, crank axis +Y) on three mounts: the "baseline" of the
# nvh-calculation web app (TRA / eTRA tuning studio). Converted by hand for mountopt.
#
# SOURCE
#   repo   Jayashree1131/nvh-calculation
#   data   client/src/utils/defaults.js            commit 3e10e274854d407afc94eb500e36fab401a63f54
#          (DEFAULTS: the values the app's "Reset Baseline" button restores)
#   model  python/engine_calc.py                   commit ea3ecfafed6dec491835f642c9b5cf0832dc011e
#          (same modal code at commit 2830eed55e1f5953b251ae76fa960ffab0d0d924)
#   targets python/reference_script.py / client/src/utils/optimizerDefaults.js
#          (commits 3e10e274854d407afc94eb500e36fab401a63f54 / feaf8bd7c680e7fa1bd23c5fec2f938e48cb21cb)
#
# RAW VALUES, AS STORED (defaults.js)
#   mass 110.5 kg; cg [2349.47, -40.89, 138.59] mm
#   inertia (kg m^2, a full 3x3 TENSOR):
#     [[ 3.932, 1.371, -0.848],
#      [ 1.371, 1.924,  0.149],
#      [-0.848, 0.149,  5.237]]
#   dynamic_stiffness_factor 1.30; torque 1000.0 (N*mm, only used for the static eTRA)
#   mounts (x, y, z mm; kx, ky, kz N/mm STATIC; roll, pitch, yaw deg):
#     LH_MOUNT  2362.4,  395.0,  279.0 ;  77,  26,  96 ; 0 0 0
#     RH_MOUNT  2337.8, -481.0,  280.0 ;  96,  26,  77 ; 0 0 0
#     RR_MOUNT  2000.0,  -50.0, -100.0 ; 100, 100, 100 ; 0 0 0
#
# CONVENTIONS FOUND IN THEIR CODE (engine_calc.py)
#   * M[3:6,3:6] = the "inertia" input used AS IS: the off-diagonals are tensor entries,
#     i.e. MINUS the products of inertia.
#   * Mount stiffness: K += B' diag(kx,ky,kz) B with B = [I | -[r]x], r = mount - CG: kx, ky, kz
#     act along the VEHICLE X, Y, Z axes. roll/pitch/yaw are sent by the UI but engine_calc.py
#     never reads them (its mount input is {name, x, y, z, kx, ky, kz}).
#   * Modal analysis uses K_dynamic = 1.30 * K_static.
#   * Their "purity" (decoupling) in engine_calc.py is diag(M)*phi^2 / sum (diagonal-M energy,
#     products of inertia dropped); reference_script.py uses the full-M energy phi*(M phi) that
#     mountopt uses. So their purities differ from mountopt's by design; frequencies do not.
#
# CONVERSION STEPS
#   1. products of inertia = -(tensor off-diagonals): xy = -1.371, xz = +0.848, yz = -0.149.
#   2. stiffness = 1.30 x static (the dynamic stiffness their modal analysis uses):
#      LH 100.1, 33.8, 124.8; RH 124.8, 33.8, 100.1; RR 130, 130, 130 N/mm.
#   3. no orientation (u, v, w = X, Y, Z), as their code does.
#   4. mounts connect the engine to ground (rigid base): their model is 6 DOF.
#
# ODD DATA: the tensor's principal moments are 1.161, 4.204, 5.728 kg m^2: I1 + I2 < I3, so it
# breaks the triangle inequality (no real rigid body has it). Flipping the off-diagonal signs
# does not fix it (1.212 + 4.061 < 5.820). Used as given; mountopt warns.
name: nvh-calculation baseline, 110.5 kg transverse engine on three mounts (rigid base)
units: {length: mm, stiffness: N/mm, mass: kg, inertia: kg*m^2, angle: deg}
# Crank axis +Y: engine_calc.py's Y_AXIS, which its TRA (`solve(I, Y_AXIS)`) and its static eTRA
# torque ([0, 0, 0, 0, T, 0]) use.
powertrain: {body: engine, crank_axis: [0, 1, 0]}
# Their stiffness inputs are STATIC; the modal analysis multiplies them by
# dynamic_stiffness_factor 1.30. `stiffness` above holds 1.30 x static, so the static analysis
# divides by the same factor and gets their static values back.
stiffness_ratio: {dynamic_to_static: 1.3}
# Their only static load: `torque` 1000.0 N*mm (1 N*m) about the crank axis, for the eTRA.
load_cases:
  etra_torque: {torque: {body: engine, moment: 1.0, axis: crank}}

bodies:
  engine:
    mass: 110.5
    cg: [2349.47, -40.89, 138.59]
    inertia: {xx: 3.932, yy: 1.924, zz: 5.237, xy: -1.371, xz: 0.848, yz: -0.149}

mounts:
  - {name: LH, connects: [engine, ground], position: [2362.4, 395.0, 279.0],  stiffness: [100.1, 33.8, 124.8]}
  - {name: RH, connects: [engine, ground], position: [2337.8, -481.0, 280.0], stiffness: [124.8, 33.8, 100.1]}
  - {name: RR, connects: [engine, ground], position: [2000.0, -50.0, -100.0], stiffness: [130, 130, 130]}

variants:
  6dof: {free: {engine: all}}

# The source stores no computed results (see README.md: our frequencies vs. a port of their code).

# Optimization: stiffness 0.5x-2x of the nominal (dynamic) values on every axis, positions
# +-20 mm. Band and separation from their own targets (reference_script.py /
# optimizerDefaults.js): FREQ_MIN_HZ 5, FREQ_MAX_HZ 30; gap >= 1.5 Hz between modes 1-2 and
# >= 2.0 Hz elsewhere: mountopt has one separation value, 1.5 Hz is used (never stricter than
# theirs). Their TRA/eTRA target of 1 deg (`tra_angle_deg`), their purity target (>= 85 %)
# and their manufacturing limits are below, commented out: the source's optimizer applies them
# to its own cases, not to this baseline.
optimization:
  variant: 6dof
  variables:
    - {path: mounts.LH.position,  lower: [2342.4, 375.0, 259.0],  upper: [2382.4, 415.0, 299.0]}
    - {path: mounts.RH.position,  lower: [2317.8, -501.0, 260.0], upper: [2357.8, -461.0, 300.0]}
    - {path: mounts.RR.position,  lower: [1980.0, -70.0, -120.0], upper: [2020.0, -30.0, -80.0]}
    - {path: mounts.LH.stiffness, lower: [50.05, 16.9, 62.4],     upper: [200.2, 67.6, 249.6]}
    - {path: mounts.RH.stiffness, lower: [62.4, 16.9, 50.05],     upper: [249.6, 67.6, 200.2]}
    - {path: mounts.RR.stiffness, lower: [65, 65, 65],            upper: [260, 260, 260]}
  constraints:
    frequency_band_hz: [5, 30]
    min_separation_hz: 1.5
    # tra_angle_deg: 1.0         # their optimizer's tra_etra_target_deg (a target there)
    # Purity >= 85 % (PURITY_MIN_PCT). Their engine_calc.py purity is the diagonal-mass energy,
    # ours (and their reference_script.py's) the full-mass one.
    # min_decoupling: {default: 0.85}
    # Manufacturing limits of a bushing (optimizerDefaults.js `manufacturing`, applied by
    # optimizer_calc.py `stiffness_ratios`): k_void / k_solid in 0.50-0.60 and
    # (k_void + k_solid) / k_axial in 6.0-6.8, where a bushing with its axis along Y (their
    # optimizer's M1 and M2) has void, axial and solid along X, Y, Z: u, v, w here. The baseline
    # gives no mount axes; holding LH and RH as such bushings is our assumption.
    # stiffness_ratios:
    #   - {mount: LH, ratio: u/w, lower: 0.50, upper: 0.60}
    #   - {mount: LH, ratio: (u+w)/v, lower: 6.0, upper: 6.8}
    #   - {mount: RH, ratio: u/w, lower: 0.50, upper: 0.60}
    #   - {mount: RH, ratio: (u+w)/v, lower: 6.0, upper: 6.8}
  objective:
    decoupling: {weight: 1.0}
    body_response: {weight: 0.0}   # no excitation in the source (its torque is static)
  solver: {options: {}}   # the default: transcription reduced, name sqp
