# The default study: every interaction type mixed at random, 8 rollouts of 12 s (the embedded default of
# `hicjax run`, written out; any key of hicjax/core/config.py can be overridden here with nested keys).
run:
  rollouts: 8
  seed: 0
scenario:
  duration: 12.0
