# The xacro test arm, expanded from arm.urdf.xacro (tests/spec/test_xacro.py): the same arm as
# arm_flat.yaml.
name: xarm
urdf: arm.urdf.xacro
xacro_args: {payload: 0.5}
packages: {xarm_description: xarm_description}
base: base
tip: flange
gravity: [0.0, 0.0, -9.81]
task: position
impedance:
  M: [2.0, 2.0, 2.0]        # kg
  B: [40.0, 40.0, 40.0]     # N*s/m
  K: [400.0, 400.0, 400.0]  # N/m
