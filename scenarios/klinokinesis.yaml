# Klinokinesis (slides, part 2): the one-bit rule "keep going if it is getting better" drives panda's
# hand to three virtual targets in turn (slide "Applications — pneumatic robot arm"), and the simulated
# two-wheel robot with a panoramic camera to a red hemisphere under two of the slides' hardware faults
# (slide "Robustness to hardware damage").
description: Klinokinesis arm reaching on panda and mobile-robot reaching under hardware faults
robot: panda
units: {angle: rad, length: m, time: s}
seed: 1
tolerances: {position: 1.0e-6}
steps:
  - klinokinesis:
      name: panda_reach
      application: arm
      frame: panda_hand_tcp
      start: default
      joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
      targets: [[0.12, 0.12, -0.08], [0.0, -0.15, 0.05], [-0.1, 0.1, 0.12]]
      eta: 0.3
      plot: panda_reach_distance.png
  - klinokinesis: {name: mobile_wheel_axis, application: mobile, fault: wheel_axis, eta: 0.1, trials: 20, plot: mobile_wheel_axis.png}
  - klinokinesis: {name: mobile_camera, application: mobile, fault: camera_obscured, eta: 0.1, trials: 20, plot: mobile_camera.png}
  - plot: {kind: joints, trajectories: [panda_reach], file: panda_reach_joints.png}
