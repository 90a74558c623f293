# SCARA-like two-link arm moving in a vertical plane (the base x–y plane, gravity along -y).
# Uniform rods: link 1 is 0.5 m and 2.0 kg, link 2 is 0.4 m and 1.2 kg; inertia m·L²/12
# about each rod's centre. Both joints turn about z; q2 is relative to link 1.
name: planar2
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
impedance:
  M: 1.5     # kg
  B: 20.0    # N·s/m
  K: 400.0   # N/m
gravity_compensation: true
