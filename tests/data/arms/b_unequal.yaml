# 4. a type-B four-bar that is NOT a parallelogram (follower 0.45 m vs driver 0.5 m, coupler
#    0.32 m vs ground 0.4 m); the first joint is prismatic (vertical mast).
name: b_unequal
actuated: [z0, q2, q3]
end_effector: {name: tool, link: l3, xyz: [0.3, 0, 0]}
main_links:
  - name: mast
    joint: {name: z0, type: prismatic, origin: {xyz: [0, 0, 0.2]}, axis: [0, 0, 1], limits: {lower: 0.0, upper: 1.0}}
    inertial: {mass: 15.0, com: [0, 0, 0.1], shape: {type: box, size: [0.3, 0.3, 0.2]}}
  - name: l2
    joint: {name: q2, type: revolute, origin: {xyz: [0, 0, 0.2]}, axis: [0, -1, 0], limits: {lower: 1.2, upper: 2.8}}
    inertial: {mass: 4.0, com: [0.25, 0, 0], shape: {type: rod, radius: 0.02, length: 0.5, axis: x}}
  - name: l3
    joint: {name: q3, type: revolute, origin: {xyz: [0.1, 0, 0.05]}, axis: [0, -1, 0], limits: {lower: -2, upper: 2}}
    inertial: {mass: 1.5, com: [0.15, 0, 0], shape: {type: rod, radius: 0.015, length: 0.3, axis: x}}
loops:
  - name: follower
    type: B
    base: mast
    link: l2
    lk1: {name: kb1, joint: {name: qb1, type: revolute, origin: {xyz: [-0.4, 0, 0.2]}, axis: [0, -1, 0]},
          inertial: {mass: 1.0, com: [0.22, 0, 0], shape: {type: rod, radius: 0.015, length: 0.45, axis: x}}}
    lk2: {name: kb2, joint: {name: qb2, type: revolute, origin: {xyz: [0.5, 0, 0]}, axis: [0, -1, 0]},
          inertial: {mass: 1.2, com: [-0.16, 0, 0], shape: {type: rod, radius: 0.015, length: 0.32, axis: x}}}
    closure: {joint: mb, kind: point, axis: [0, -1, 0], predecessor: {xyz: [0.45, 0, 0]}, successor: {xyz: [-0.32, 0, 0]}}
    assembly_mode: 1
