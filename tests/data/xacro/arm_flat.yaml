# The xacro test arm, read from arm_flat.urdf: the same arm as arm.yaml (tests/spec/test_xacro.py).
name: xarm
urdf: arm_flat.urdf
base: base
tip: flange
gravity: [0.0, 0.0, -9.81]
task: position
impedance:
  M: [2.0, 2.0, 2.0]        # kg
  B: [40.0, 40.0, 40.0]     # N*s/m
  K: [400.0, 400.0, 400.0]  # N/m
