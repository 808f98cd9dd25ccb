"""The closed loop: one control cycle as stage calls and a rollout of them, a config compiled into a run's plan, and
the batch execution."""
