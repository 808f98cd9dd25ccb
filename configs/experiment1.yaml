# Paper, experiment 1 (intended interactions, a restless patient), compressed in time: recovery and
# contact, the patient leans into the probe and pushes it, the doctor grasps and leads the probe (guiding),
# the head turns away (contact lost, recovery), a sneeze, then scanning to the end.
run:
  rollouts: 1
scenario:
  duration: 16.0
  known_at: [0.3, 0.3]
  scan_T: 20.0        # the paper's slow scan (5 mm/s)
  scan_length: 0.10
  randomize_model: false
  lean:     {prob: 1.0, onset: [3.0, 3.0], duration: [1.2, 1.2], magnitude: [0.015, 0.015]}
  push:     {prob: 1.0, onset: [5.0, 5.0], duration: [0.5, 0.5], magnitude: [12.0, 12.0]}
  grasp:    {prob: 1.0, onset: [6.5, 6.5], duration: [2.0, 2.0], magnitude: [0.06, 0.06]}
  turn:     {prob: 1.0, onset: [10.5, 10.5], duration: [0.8, 0.8], magnitude: [0.10, 0.10]}
  sneeze:   {prob: 1.0, onset: [13.0, 13.0], duration: [0.2, 0.2], magnitude: [0.012, 0.012]}
  sway:     {prob: 0.0}
  approach: {prob: 0.0}
  contact:  {prob: 0.0}
