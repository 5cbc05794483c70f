# Klinokinesis on the simulated mobile robot (slides, part 2, "Robustness to hardware damage"): a
# two-wheel robot with a panoramic camera drives to a red hemisphere, told only whether the number of
# red pixels grew, under each of the slides' four hardware faults. The mobile robot is simulated by the
# step itself; the scenario's robot (panda) is not moved. `check` compares each step's path (the first
# two trials' x, y, heading every 0.1 s) and its figures (success rate, median time to the target, mean
# travel efficiency) with the goldens in golden/mobile_faults/.
description: Mobile-robot reaching by the one-bit rule under the four hardware faults
robot: panda
seed: 7
tolerances: {position: 1.0e-9}
steps:
  - klinokinesis: {name: wheel_size, application: mobile, fault: wheel_size, eta: 0.1, trials: 10, paths: 2, plot: wheel_size.png}
  - klinokinesis: {name: wheel_axis, application: mobile, fault: wheel_axis, eta: 0.1, trials: 10, paths: 2, plot: wheel_axis.png}
  - klinokinesis: {name: wheel_uncontrollable, application: mobile, fault: wheel_uncontrollable, eta: 0.1, trials: 10, paths: 2, plot: wheel_uncontrollable.png}
  - klinokinesis: {name: camera_obscured, application: mobile, fault: camera_obscured, eta: 0.1, trials: 10, paths: 2, plot: camera_obscured.png}
