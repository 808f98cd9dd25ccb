"""The bottom layer: the typed configuration, the recording, small maths (SO(3), linear algebra, profiles), I/O
helpers, and the data types the stages exchange (world: what a rollout is given; signals: what one cycle's stages
compute)."""
