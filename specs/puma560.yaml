# Unimation PUMA 560, 6 revolute joints, classic (standard, distal) Denavit–Hartenberg.
#
# SOURCES
#   Every kinematic and link-inertial number comes from Peter Corke's Robotics Toolbox model
#   `mdl_puma560` (RTB for MATLAB, models/mdl_puma560.m, "params of 8/95"; the same numbers
#   are in the Python RTB's models/DH/Puma560.py except for the base height d1, see below).
#   That model cites:
#     [AKB86] B. Armstrong, O. Khatib, J. Burdick, "The explicit dynamic model and inertial
#             parameters of the PUMA 560 arm", Proc. IEEE ICRA 1986, pp. 510-518
#             (link masses, centres of mass, inertias; Corke re-expressed them in standard
#             DH frames, swapping y and z for links 3-5, and fixed COG errors in 8/95);
#     [CA94]  P. Corke, B. Armstrong-Hélouvry, "A search for consensus among model
#             parameters reported for the PUMA 560 robot", Proc. IEEE ICRA 1994,
#             pp. 1608-1613 (kinematics, d3 = 0.15005 m, and the consensus dynamic set);
#     [WC91]  L.-C. T. Wang, C. C. Chen, "A combined optimization method for solving the
#             inverse kinematics problem of mechanical manipulators", IEEE Trans. Robotics
#             and Automation 7(4), 1991, p. 489 (the joint limits below).
#   Alpha values follow Paul / ARCL (the negative of Lee's), so q = 0 is a "righty" arm.
#
# UNITS  SI throughout: m, rad, kg, kg·m², s; gravity in m/s².
#
# FRAMES AND q = 0
#   Base frame 0: z0 up along joint 1's axis, origin on joint 1's axis at the height of the
#   shoulder (joint 2) axis — mdl_puma560 has d1 = 0; the Python RTB's Puma560 instead puts
#   the base 0.672 m lower, at the mounting surface (d1 = 0.672). We follow mdl_puma560.
#   All DH theta offsets are 0, so q = 0 is Corke's `qz` ("zero angles, L shaped pose"):
#   the upper arm is horizontal along +x0, the shoulder axis z1 points along -y0, the forearm
#   points straight up (+z0) and the wrist is unrotated. Frame 6 is then at
#   (0.4521, -0.15005, 0.4318) m with the same orientation as the base frame.
#   Frame 6 is at the wrist centre (d6 = 0 in this model): there is no flange offset.
#
# LINK INERTIALS  `com` and `inertia` (about the centre of mass) are in link i's DH frame
#   (frame i, at the distal end of link i), exactly the convention of Corke's `r` and `I`.
#   All products of inertia are zero in the source. Rotor (armature) inertia Jm and the gear
#   ratios G are deliberately NOT included: link rigid-body parameters only.
#   Total link mass: 0 + 17.4 + 4.8 + 0.82 + 0.34 + 0.09 = 23.45 kg.
#
#   Two published tensors are not physically realisable and impgen rejects them (principal
#   moments must satisfy the triangle inequality). They are completed as follows; every
#   other inertial number is exactly the source's:
#   * link 1: the source gives I = diag(0, 0.35, 0) with m = 0 — only the moment about
#     joint 1's axis (y1 = z0) is known ([AKB86] found no mass, and only this moment enters
#     tau1). We set ixx = izz = 0.175, the smallest equal values with ixx + izz >= iyy.
#     Link 1 only ever turns about y1 with its (massless) centre on the axis, so ixx and izz
#     have no effect at all on the dynamics.
#   * link 3: the source gives diag(0.066, 0.086, 0.0125), but 0.066 + 0.0125 < 0.086. We
#     raise ixx from 0.066 to 0.0735 (= iyy - izz), keeping iyy (the moment about the elbow
#     axis, y3 = -z2) and izz as published. Since y3 is always perpendicular to z0, ixx3 and
#     izz3 only enter the joint-1 diagonal inertia I(q)[0,0]; the change adds at most
#     0.0075 kg·m² there (and the Coriolis terms derived from it), and leaves every other
#     element of I(q), and gravity, as published (checked in tests/arm/test_puma560_data.py).
#
# FRICTION  None. mdl_puma560 gives viscous (B) and Coulomb (Tc) friction measured at the
#   motor, not link-referred values; referring them to the link needs the gear ratios, which
#   this spec deliberately leaves out, so no friction is modelled.
#
# JOINT LIMITS  From mdl_puma560's qlim, citing [WC91], converted from degrees to rad.
#
# TOOL  Identity: the tool frame is DH frame 6.
#
# IMPEDANCE  M, B and K below are our own choice for this project, not from any source.
name: puma560
description: Unimation PUMA 560, Corke mdl_puma560 (Armstrong-Khatib-Burdick 1986) link parameters
gravity: [0.0, 0.0, -9.81]
joints:
  - name: waist
    type: revolute
    dh: {convention: classic, a: 0.0, alpha: 1.5707963267948966, d: 0.0, theta: 0.0}  # alpha = +pi/2
    limits: {lower: -2.792526803190927, upper: 2.792526803190927}  # -160 .. 160 deg
    link:
      mass: 0.0  # [AKB86] found no value; irrelevant to tau1 (centre on the joint axis)
      com: [0.0, 0.0, 0.0]
      inertia: {ixx: 0.175, iyy: 0.35, izz: 0.175, ixy: 0.0, ixz: 0.0, iyz: 0.0}  # source: iyy 0.35 only; ixx, izz completed (see header)
  - name: shoulder
    type: revolute
    dh: {convention: classic, a: 0.4318, alpha: 0.0, d: 0.0, theta: 0.0}
    limits: {lower: -0.7853981633974483, upper: 3.9269908169872414}  # -45 .. 225 deg
    link:
      mass: 17.4
      com: [-0.3638, 0.006, 0.2275]
      inertia: {ixx: 0.13, iyy: 0.524, izz: 0.539, ixy: 0.0, ixz: 0.0, iyz: 0.0}
  - name: elbow
    type: revolute
    dh: {convention: classic, a: 0.0203, alpha: -1.5707963267948966, d: 0.15005, theta: 0.0}  # alpha = -pi/2
    limits: {lower: -3.9269908169872414, upper: 0.7853981633974483}  # -225 .. 45 deg
    link:
      mass: 4.8
      com: [-0.0203, -0.0141, 0.070]
      inertia: {ixx: 0.0735, iyy: 0.086, izz: 0.0125, ixy: 0.0, ixz: 0.0, iyz: 0.0}  # source ixx 0.066, raised (see header)
  - name: wrist_roll
    type: revolute
    dh: {convention: classic, a: 0.0, alpha: 1.5707963267948966, d: 0.4318, theta: 0.0}  # alpha = +pi/2
    limits: {lower: -1.9198621771937625, upper: 2.9670597283903604}  # -110 .. 170 deg
    link:
      mass: 0.82
      com: [0.0, 0.019, 0.0]
      inertia: {ixx: 0.0018, iyy: 0.0013, izz: 0.0018, ixy: 0.0, ixz: 0.0, iyz: 0.0}
  - name: wrist_pitch
    type: revolute
    dh: {convention: classic, a: 0.0, alpha: -1.5707963267948966, d: 0.0, theta: 0.0}  # alpha = -pi/2
    limits: {lower: -1.7453292519943295, upper: 1.7453292519943295}  # -100 .. 100 deg
    link:
      mass: 0.34
      com: [0.0, 0.0, 0.0]
      inertia: {ixx: 0.0003, iyy: 0.0004, izz: 0.0003, ixy: 0.0, ixz: 0.0, iyz: 0.0}
  - name: wrist_yaw
    type: revolute
    dh: {convention: classic, a: 0.0, alpha: 0.0, d: 0.0, theta: 0.0}
    limits: {lower: -4.642575810304916, upper: 4.642575810304916}  # -266 .. 266 deg
    link:
      mass: 0.09
      com: [0.0, 0.0, 0.032]
      inertia: {ixx: 0.00015, iyy: 0.00015, izz: 0.00004, ixy: 0.0, ixz: 0.0, iyz: 0.0}
tool: {xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}  # identity: tool frame = DH frame 6
task: pose
impedance:  # our choice, not from the sources
  M: {m: 2.0, I: 0.05}                 # kg (translation), kg·m² (rotation)
  B: [40.0, 40.0, 40.0, 1.0, 1.0, 1.0]  # N·s/m x3, N·m·s/rad x3
  K: [600.0, 600.0, 600.0, 20.0, 20.0, 20.0]  # N/m x3, N·m/rad x3
gravity_compensation: true
