# Where to pin the boom cylinder of the mini excavator (robots/examples/mini_excavator):
# the barrel's base pin on the turntable (x ahead of the swing axis, z below the bearing) and
# the rod's lug under the boom (distance out from the boom foot). Each candidate is a new
# description; its workspace (boom and stick strokes swept, swing and bucket held) and the
# holding forces there with a 50 kg payload, plus the inverse dynamics of the dig cycle.
name: boom_mounts
base: ../mini_excavator.yaml
parameters:
  - {name: foot_x, path: "loops[boom_cyl].lk1.joint.origin.xyz[0]", range: [0.40, 0.60], count: 3}
  - {name: foot_z, path: "loops[boom_cyl].lk1.joint.origin.xyz[2]", range: [-0.36, -0.24], count: 3}
  - {name: lug_x, path: "loops[boom_cyl].closure.successor.xyz[0]", values: [0.9, 1.0, 1.1]}
sampling: {method: grid}
evaluation:
  workspace: {grid: 7, fix: {q1: 0.0, q4: -0.5}}
  trajectory: {file: ../dig.csv}
  payload: 50.0
metrics: [peak_force, workspace_area, reachable_fraction, min_sigma_jz, min_transmission_deg]
constraints: {strokes_closable: true, force_limits: true, min_transmission_deg: 10.0}
chunk_size: 3
