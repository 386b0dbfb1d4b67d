# The 122.922 kg engine of nvhteam_123kg.yaml, entered as its source stores it: the mount
# orientations as NVHteam's Euler angles and the inertia as the tensor itself. Same system,
# same frequencies (tests/test_forms.py checks it against the hand conversion in
# nvhteam_123kg.yaml, which also lists the source, its conventions and every raw value).
#
# SOURCE
#   repo   hojjatkarami/NVHteam
#   data   InputParameters.m   commit 513c50408905033bc83be61a1a6317d062d4f3f0
#   model  stiff_cal.m         commit 00d69af420e626115c0aee33943c50fe637369ea
#
# AS STORED, AND AS ENTERED HERE
#   eng.I = [5.163 0.301 -0.3680; 0.301 3.458 0.222; -0.3680 0.222 4.431] (kg m^2): the tensor
#     (their M = [m*eye(3) 0; 0 eng.I]) -> inertia: {tensor: ...}, no sign change.
#   o_1 = [0 0 90], o_2 = [0 0 0], o_3 = [0 -10 0] (deg) with A(o) = Rz(o3) Ry(o2) Rx(o1)
#     mapping local to global (k_global = A k_local A') -> orientation: {euler_deg: o_i,
#     sequence: zyx}: mountopt's convention is the same, angles about x, y, z.
#   k_l_i (N/m) -> N/mm; positions P_i in their CAD frame, mm, as in nvhteam_123kg.yaml.
name: NVHteam InputParameters.m, 122.9 kg engine on three mounts (rigid base), as stored
units: {length: mm, stiffness: N/mm, mass: kg, inertia: kg*m^2, angle: deg}
powertrain: engine

bodies:
  engine:
    mass: 122.922
    cg: [807.342, 153.998, 312.416]
    inertia:
      tensor:
        - [5.163, 0.301, -0.3680]
        - [0.301, 3.458, 0.222]
        - [-0.3680, 0.222, 4.431]

mounts:
  - name: m1
    connects: [engine, ground]
    position: [900, 476.267, 440.66]
    stiffness: [91, 200, 155]
    orientation: {euler_deg: [0, 0, 90], sequence: zyx}       # o_1
  - name: m2
    connects: [engine, ground]
    position: [1133, -182.685, 57]
    stiffness: [147, 61, 140]
    orientation: {euler_deg: [0, 0, 0], sequence: zyx}        # o_2
  - name: m3
    connects: [engine, ground]
    position: [619.09, -122, 116.167]
    stiffness: [80, 156, 150]
    orientation: {euler_deg: [0, -10, 0], sequence: zyx}      # o_3

variants:
  6dof: {free: {engine: all}}
