"""The study tools: per-rollout metrics, paired statistics, runs, sweeps and their tables and figures."""
