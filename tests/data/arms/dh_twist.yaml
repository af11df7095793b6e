# 7. DH rows with non-zero theta, d, a, alpha everywhere; a crank-rocker (type A, driven at the
#    crank) between l1 and l2 written with explicit origins in O_1; off-diagonal inertias.
name: dh_twist
actuated: [q1, qk1, q3, q4]
end_effector: {name: tool, link: l4, xyz: [0.05, 0.02, 0.1]}
main_links:
  - name: l1
    joint: {name: q1, type: revolute, dh: {theta: 0.1, d: 0.5, a: 0.1, alpha: 1.5707963267948966},
            limits: {lower: -3, upper: 3}}
    inertial: {mass: 9.0, com: [-0.05, -0.2, 0.01], inertia: {ixx: 0.08, ixy: 0.004, ixz: 0.001, iyy: 0.03, iyz: -0.002, izz: 0.08}}
  - name: l2
    joint: {name: q2, type: revolute, dh: {theta: 0.2, d: 0.08, a: 0.6, alpha: 0.3}}
    inertial: {mass: 4.0, com: [-0.3, 0.01, -0.02], inertia: {ixx: 0.004, ixy: 0.001, ixz: -0.0007, iyy: 0.12, iyz: 0.0003, izz: 0.12}}
  - name: l3
    joint: {name: q3, type: revolute, dh: {theta: -0.4, d: -0.05, a: 0.4, alpha: -1.2}, limits: {lower: -2.5, upper: 2.5}}
    inertial: {mass: 2.5, com: [-0.2, 0.0, 0.02], inertia: {ixx: 0.003, ixy: -0.0006, ixz: 0.0004, iyy: 0.035, iyz: 0.0, izz: 0.034}}
  - name: l4
    joint: {name: q4, type: revolute, dh: {theta: 0.5, d: 0.1, a: 0.05, alpha: 0.7}, limits: {lower: -3, upper: 3}}
    inertial: {mass: 1.2, com: [0.0, 0.01, 0.05], inertia: {ixx: 0.002, ixy: 0.0002, ixz: -0.0001, iyy: 0.0022, iyz: 0.0003, izz: 0.0012}}
loops:
  - name: crank
    type: A
    base: l1
    link: l2
    lk1: {name: k1, joint: {name: qk1, type: revolute, origin: {xyz: [-0.3, 0.05, 0.0]}, axis: [0, 0, 1]},
          inertial: {mass: 0.5, com: [0.05, 0, 0], inertia: {ixx: 0.0001, ixy: 0.00001, ixz: 0.0, iyy: 0.0005, iyz: 0.0, izz: 0.0005}}}
    lk2: {name: k2, joint: {name: qk2, type: revolute, origin: {xyz: [0.1, 0, 0]}, axis: [0, 0, 1]},
          inertial: {mass: 1.0, com: [0.175, 0, 0], shape: {type: rod, radius: 0.015, length: 0.35, axis: x}}}
    closure: {joint: mc, kind: point, axis: [0, 0, 1],
              predecessor: {xyz: [0.35, 0, 0]}, successor: {xyz: [-0.3, -0.023641616532907164, -0.07642691913004848]}}
    assembly_mode: 1
