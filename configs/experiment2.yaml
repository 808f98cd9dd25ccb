# Paper, experiment 2 (unintended interactions): while scanning, the doctor's hand comes close to the
# elbow (avoiding in the null space), leaves, and later presses on it (contacting, compliant null space).
run:
  rollouts: 1
scenario:
  duration: 11.0
  known_at: [0.3, 0.3]
  scan_T: 20.0        # the paper's slow scan (5 mm/s)
  scan_length: 0.10
  randomize_model: false
  approach: {prob: 1.0, onset: [3.0, 3.0], duration: [2.0, 2.0], magnitude: [0.02, 0.02]}
  contact:  {prob: 1.0, onset: [7.0, 7.0], duration: [1.5, 1.5], magnitude: [20.0, 20.0]}  # [N]
  push:     {prob: 0.0}
  sway:     {prob: 0.0}
  lean:     {prob: 0.0}
  turn:     {prob: 0.0}
  sneeze:   {prob: 0.0}
  grasp:    {prob: 0.0}
