# The three-link planar linkage of Hogan (1985), Part II, Fig. 2 and Table 1: shoulder,
# elbow and wrist pin joints about z, links of uniform rods 3 m, 2 m and 1 m long at
# 1 kg/m (so 3, 2 and 1 kg; inertia m·L²/12 about each centre), moving in a horizontal
# plane (no gravity), no friction. Joint angles are relative; all links lie along base x
# at q = 0. The impedance is ours (the paper studies the linkage's own mobility).
name: arm3_planar
gravity: [0.0, 0.0, 0.0]
joints:
  - name: shoulder
    type: revolute
    axis: [0, 0, 1]
    link: {mass: 3.0, com: [1.5, 0, 0], inertia: {ixx: 0.0, iyy: 2.25, izz: 2.25}}  # 3·3²/12
  - name: elbow
    type: revolute
    origin: {xyz: [3.0, 0, 0]}
    axis: [0, 0, 1]
    link: {mass: 2.0, com: [1.0, 0, 0], inertia: {ixx: 0.0, iyy: 0.6666666666666666, izz: 0.6666666666666666}}
  - name: wrist
    type: revolute
    origin: {xyz: [2.0, 0, 0]}
    axis: [0, 0, 1]
    link: {mass: 1.0, com: [0.5, 0, 0], inertia: {ixx: 0.0, iyy: 0.08333333333333333, izz: 0.08333333333333333}}
tool: {xyz: [1.0, 0, 0]}
task: planar
impedance:
  M: 2.0
  B: 30.0
  K: 300.0
null_space:
  K: 20.0
  B: 5.0
  q_rest: [0.0, 1.2, 0.8]
