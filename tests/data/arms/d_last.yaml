# 2. a type-D loop on the LAST link: the tool sits on the rocker (lk2, the output link).
name: d_last
actuated: [q1, q2, qk1]
end_effector: {name: tool, link: rocker, xyz: [0.25, 0, 0]}
main_links:
  - name: l1
    joint: {name: q1, type: revolute, origin: {xyz: [0, 0, 0]}, axis: [0, 0, 1], limits: {lower: -3, upper: 3}}
    inertial: {mass: 8.0, com: [0, 0, 0.15], shape: {type: cylinder, radius: 0.08, length: 0.3, axis: z}}
  - name: l2
    joint: {name: q2, type: revolute, origin: {xyz: [0, 0, 0.3]}, axis: [0, -1, 0], limits: {lower: -1.5, upper: 1.5}}
    inertial: {mass: 4.0, com: [0.25, 0, 0], shape: {type: rod, radius: 0.02, length: 0.5, axis: x}}
  - name: l3
    joint: {name: q3, type: revolute, origin: {xyz: [0.08, 0, 0]}, axis: [0, -1, 0]}
    inertial: {mass: 1.0, com: [0.125, 0, 0], shape: {type: rod, radius: 0.01, length: 0.25, axis: x}}
loops:
  - name: wrist
    type: D
    base: l2
    link: l3
    lk1: {name: crank, joint: {name: qk1, type: revolute, origin: {xyz: [0.5, 0, 0]}, axis: [0, -1, 0]},
          inertial: {mass: 0.3, com: [0.04, 0, 0], shape: {type: rod, radius: 0.01, length: 0.08, axis: x}}}
    lk2: {name: rocker, joint: {name: qk2, type: revolute, origin: {xyz: [0.25, 0, 0]}, axis: [0, -1, 0]},
          inertial: {mass: 0.8, com: [0.12, 0, 0], shape: {type: rod, radius: 0.015, length: 0.3, axis: x}}}
    closure: {joint: mw, kind: point, axis: [0, -1, 0],
              predecessor: {xyz: [0.2, 0, 0]}, successor: {xyz: [0.8, 0, 0]}}
    assembly_mode: 1
