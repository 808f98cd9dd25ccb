"""The simulated world: the scene and the arm's rigid-body model, the randomized scenarios, the humans, the sensors and
the MJX physics step."""
