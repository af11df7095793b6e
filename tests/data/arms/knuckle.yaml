# 6. a knuckle crane written in DH rows with non-zero offsets, three described cylinders
#    (lift, fold, jib) whose pins are in the paper frames O_i.
name: knuckle
actuated: [q1, lift_stroke, fold_stroke, jib_stroke]
end_effector: {name: hook, link: jib, xyz: [0.1, -0.05, 0]}
main_links:
  - name: column
    joint: {name: q1, type: revolute, dh: {theta: 0.0, d: 1.2, a: 0.2, alpha: 1.5707963267948966},
            limits: {lower: -3.0, upper: 3.0, effort: 8000, velocity: 0.5}}
    inertial: {mass: 200.0, com: [-0.2, -0.6, 0], shape: {type: box, size: [0.3, 1.2, 0.3]}}
  - name: main
    joint: {name: q2, type: revolute, dh: {theta: 0.3, d: 0.05, a: 2.4, alpha: 0.0}}
    inertial: {mass: 120.0, com: [-1.2, 0, 0], shape: {type: box, size: [2.4, 0.2, 0.2]}}
  - name: outer
    joint: {name: q3, type: revolute, dh: {theta: -0.5, d: -0.05, a: 2.0, alpha: 0.0}}
    inertial: {mass: 80.0, com: [-1.0, 0, 0], shape: {type: box, size: [2.0, 0.18, 0.18]}}
  - name: jib
    joint: {name: q4, type: revolute, dh: {theta: 0.2, d: 0.0, a: 1.0, alpha: 0.0}}
    inertial: {mass: 40.0, com: [-0.5, 0, 0], shape: {type: box, size: [1.0, 0.15, 0.15]}}
cylinders:
  - {name: lift, base: column, link: main, base_pin: [0.05, -0.5, 0], link_pin: [-0.8, -0.2, -0.05],
     closed_length: 1.4, stroke: 0.6, bore: 0.1, rod: 0.06, relief_pressure: 25.0e+6, assembly_mode: -1}
  - {name: fold, base: main, link: outer, base_pin: [-1.0, -0.25, -0.05], link_pin: [-1.7, -0.2, 0],
     closed_length: 0.75, stroke: 0.42, bore: 0.09, rod: 0.05, relief_pressure: 25.0e+6, assembly_mode: -1}
  - {name: jib, base: outer, link: jib, base_pin: [-0.8, 0.2, 0], link_pin: [-0.8, 0.15, 0],
     closed_length: 0.8, stroke: 0.22, bore: 0.06, rod: 0.035, relief_pressure: 25.0e+6, assembly_mode: 1}
