# 5. a loop with a PRISMATIC PASSIVE member: type B, the driven crank l2 pushes a coupler kb2
#    whose far end is pinned on a passive slider kb1 running along the base's x axis
#    (an offset slider-crank, offset 0.05 m).
name: slider_b
actuated: [q1, q2, q3]
end_effector: {name: tool, link: l3, xyz: [0.2, 0, 0]}
main_links:
  - name: l1
    joint: {name: q1, type: revolute, origin: {xyz: [0, 0, 0]}, axis: [0, 0, 1], limits: {lower: -3, upper: 3}}
    inertial: {mass: 8.0, com: [0, 0, 0.15], shape: {type: cylinder, radius: 0.08, length: 0.3, axis: z}}
  - name: l2
    joint: {name: q2, type: revolute, origin: {xyz: [0, 0, 0.3]}, axis: [0, -1, 0], limits: {lower: -3, upper: 3}}
    inertial: {mass: 1.0, com: [0.05, 0, 0], shape: {type: rod, radius: 0.02, length: 0.1, axis: x}}
  - name: l3
    joint: {name: q3, type: revolute, origin: {xyz: [0.0, 0, 0]}, axis: [0, -1, 0], limits: {lower: -2, upper: 2}}
    inertial: {mass: 0.5, com: [0.1, 0, 0], shape: {type: rod, radius: 0.01, length: 0.2, axis: x}}
loops:
  - name: slider
    type: B
    base: l1
    link: l2
    lk1: {name: kb1, joint: {name: xb1, type: prismatic, origin: {xyz: [0.0, 0, 0.35]}, axis: [1, 0, 0],
                             limits: {lower: -1.0, upper: 1.0}},
          inertial: {mass: 0.8, com: [0, 0, 0], shape: {type: box, size: [0.08, 0.05, 0.05]}}}
    lk2: {name: kb2, joint: {name: qb2, type: revolute, origin: {xyz: [0.1, 0, 0]}, axis: [0, -1, 0]},
          inertial: {mass: 0.6, com: [0.15, 0, 0], shape: {type: rod, radius: 0.012, length: 0.3, axis: x}}}
    closure: {joint: ms, kind: point, axis: [0, -1, 0], predecessor: {xyz: [0, 0, 0]}, successor: {xyz: [0.3, 0, 0]}}
    assembly_mode: 1
