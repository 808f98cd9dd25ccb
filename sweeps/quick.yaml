# A small grid that runs in a few minutes on a 2-core CPU: the contact-force threshold f_0 against the
# null-space stiffness K2g, 3 randomized rollouts of 4 s per point (the default interaction mix).
base: configs/default.yaml
overrides:
  scenario.duration: 4.0
axes:
  factors.f_0: [8.0, 12.0, 16.0]
  controller.K2g: [25.0, 50.0]
combine: grid
rollouts: 3
seed: 0
objective: {metric: scan_force_rms_err, goal: min}
chunk: 6
