# 1. first joint prismatic (a rail along x), a boom lifted by a cylinder mounted the other way
#    round: the ROD pivots on the carriage (lk1), the heavy BARREL slides on it (lk2) and its
#    closed end (0.35 m beyond the barrel frame) is pinned on the boom.
name: rail_cyl
actuated: [x0, qk2, q3]
end_effector: {name: tool, link: l3, xyz: [0.45, 0, 0.02]}
main_links:
  - name: carriage
    joint: {name: x0, type: prismatic, origin: {xyz: [0, 0, 0.1]}, axis: [1, 0, 0],
            limits: {lower: -0.8, upper: 0.8, effort: 2000, velocity: 0.5}}
    inertial: {mass: 20.0, com: [0, 0, 0.1], shape: {type: box, size: [0.4, 0.3, 0.2]}}
  - name: boom
    joint: {name: q2, type: revolute, origin: {xyz: [0.1, 0, 0.25]}, axis: [0, -1, 0]}
    inertial: {mass: 6.0, com: [0.3, 0, 0.01], shape: {type: box, size: [0.6, 0.06, 0.08]}}
  - name: l3
    joint: {name: q3, type: revolute, origin: {xyz: [0.6, 0, 0]}, axis: [0, -1, 0],
            limits: {lower: -2.0, upper: 2.0}}
    inertial: {mass: 2.5, com: [0.22, 0, 0], shape: {type: rod, radius: 0.02, length: 0.45, axis: x}}
loops:
  - name: lift
    type: A
    base: carriage
    link: boom
    lk1: {name: rod, joint: {name: qk1, type: revolute, origin: {xyz: [-0.25, 0, 0.15]}, axis: [0, -1, 0]},
          inertial: {mass: 0.6, com: [0.15, 0, 0], shape: {type: rod, radius: 0.012, length: 0.3, axis: x}}}
    lk2: {name: barrel, joint: {name: qk2, type: prismatic, origin: {xyz: [0.05, 0, 0]}, axis: [1, 0, 0],
                                limits: {lower: 0.0, upper: 0.2}},
          inertial: {mass: 2.4, com: [0.2, 0, 0], shape: {type: tube, radius: 0.03, inner_radius: 0.02, length: 0.35, axis: x}}}
    closure: {joint: mlift, kind: point, axis: [0, -1, 0],
              predecessor: {xyz: [0.35, 0, 0]}, successor: {xyz: [0.3, 0, -0.04]}}
    assembly_mode: -1
