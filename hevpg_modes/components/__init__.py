"""Component models: engine, motor-generators, battery, vehicle road load."""
