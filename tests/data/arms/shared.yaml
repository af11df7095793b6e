# 3. two loops sharing a link: l2 is the output of cylinder 'lift' (type A, on l1) and the base
#    of four-bar 'elbow' (type C: crank kc1 on l2 carries l3, rocker kc2 on l2 cut against l3).
#    Inertias given as full tensors with off-diagonal terms.
name: shared
actuated: [q1, lift_s, qc1, q4]
end_effector: {name: tool, link: l4, xyz: [0.15, 0.0, 0.0]}
main_links:
  - name: l1
    joint: {name: q1, type: revolute, origin: {xyz: [0, 0, 0]}, axis: [0, 0, 1], limits: {lower: -3, upper: 3}}
    inertial: {mass: 12.0, com: [0.01, 0.02, 0.15], inertia: {ixx: 0.12, ixy: 0.01, ixz: -0.005, iyy: 0.11, iyz: 0.004, izz: 0.05}}
  - name: l2
    joint: {name: q2, type: revolute, origin: {xyz: [0, 0, 0.35]}, axis: [0, -1, 0]}
    inertial: {mass: 5.0, com: [0.3, 0.0, 0.02], inertia: {ixx: 0.008, ixy: 0.0005, ixz: 0.002, iyy: 0.16, iyz: 0.0, izz: 0.155}}
  - name: l3
    joint: {name: q3, type: revolute, origin: {xyz: [0.1, 0, 0]}, axis: [0, -1, 0]}
    inertial: {mass: 2.0, com: [0.2, 0, 0.01], inertia: {ixx: 0.003, ixy: 0.0, ixz: 0.0008, iyy: 0.03, iyz: 0.0, izz: 0.029}}
  - name: l4
    joint: {name: q4, type: revolute, origin: {xyz: [0.4, 0, 0]}, axis: [1, 0, 0], limits: {lower: -3, upper: 3}}
    inertial: {mass: 1.0, com: [0.07, 0.01, 0.0], inertia: {ixx: 0.002, ixy: -0.0003, ixz: 0.0, iyy: 0.0015, iyz: 0.0002, izz: 0.0016}}
loops:
  - name: lift
    type: A
    base: l1
    link: l2
    lk1: {name: barrel, joint: {name: lift_p, type: revolute, origin: {xyz: [-0.3, 0, 0.2]}, axis: [0, -1, 0]},
          inertial: {mass: 1.5, com: [0.15, 0, 0], shape: {type: tube, radius: 0.03, inner_radius: 0.02, length: 0.3, axis: x}}}
    lk2: {name: rodl, joint: {name: lift_s, type: prismatic, origin: {xyz: [0.3, 0, 0]}, axis: [1, 0, 0],
                              limits: {lower: 0.02, upper: 0.25}},
          inertial: {mass: 0.7, com: [-0.15, 0, 0], shape: {type: rod, radius: 0.015, length: 0.3, axis: x}}}
    closure: {joint: mlift, kind: point, axis: [0, -1, 0], predecessor: {xyz: [0, 0, 0]}, successor: {xyz: [0.3, 0, -0.05]}}
    assembly_mode: -1
  - name: elbow
    type: C
    base: l2
    link: l3
    lk1: {name: kc1, joint: {name: qc1, type: revolute, origin: {xyz: [0.6, 0, 0]}, axis: [0, -1, 0]},
          inertial: {mass: 0.4, com: [0.05, 0, 0], shape: {type: rod, radius: 0.01, length: 0.1, axis: x}}}
    lk2: {name: kc2, joint: {name: qc2, type: revolute, origin: {xyz: [0.25, 0, 0]}, axis: [0, -1, 0]},
          inertial: {mass: 0.6, com: [0.14, 0, 0], shape: {type: rod, radius: 0.012, length: 0.28, axis: x}}}
    closure: {joint: mel, kind: point, axis: [0, -1, 0], predecessor: {xyz: [0.28, 0, 0]}, successor: {xyz: [0.32, 0, 0]}}
    assembly_mode: 1
