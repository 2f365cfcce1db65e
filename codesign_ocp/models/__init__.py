"""Model components: the physics of each system and its co-design problem."""
