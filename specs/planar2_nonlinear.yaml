# planar2 (SCARA-like two-link arm in a vertical plane, gravity along -y) with a nonlinear
# impedance: a force-limited spring. Along each axis the spring force is
# f_max·tanh(k_scale·400·e/f_max): 400·k_scale N/m near X0, never more than f_max N, so a
# contact or a large set-point jump is met with at most f_max. k_scale and f_max are
# commands, set at run time in the C input c = (k_scale, f_max).
#
# The arm itself, as specs/planar2.yaml:
# Uniform rods: link 1 is 0.5 m and 2.0 kg, link 2 is 0.4 m and 1.2 kg; inertia m·L²/12
# about each rod's centre. Both joints turn about z; q2 is relative to link 1.
name: planar2_nonlinear
gravity: [0.0, -9.81, 0.0]
joints:
  - name: shoulder
    type: revolute
    origin: {xyz: [0.0, 0.0, 0.0]}
    axis: [0, 0, 1]
    friction: {viscous: 0.1}
    link:
      mass: 2.0
      com: [0.25, 0.0, 0.0]
      inertia: {ixx: 0.0, iyy: 0.041666666666666664, izz: 0.041666666666666664}  # 2.0·0.5²/12
  - name: elbow
    type: revolute
    origin: {xyz: [0.5, 0.0, 0.0]}
    axis: [0, 0, 1]
    friction: {viscous: 0.1}
    link:
      mass: 1.2
      com: [0.2, 0.0, 0.0]
      inertia: {ixx: 0.0, iyy: 0.016, izz: 0.016}  # 1.2·0.4²/12
tool: {xyz: [0.4, 0.0, 0.0]}
task: planar
commands:  # the command set {c}: run-time scalars, in this order in the input c
  k_scale: {default: 1.0, min: 0.0, max: 4.0}  # stiffness scale, 1
  f_max: {default: 20.0, min: 1.0, max: 200.0}  # force limit, N
impedance:
  M: 1.5     # kg
  B: 20.0    # N·s/m
  K:         # N: a force F_K(e), separable, so the gradient of a potential
    force: ["f_max*tanh(400*k_scale*e[0]/f_max)", "f_max*tanh(400*k_scale*e[1]/f_max)"]
gravity_compensation: true
