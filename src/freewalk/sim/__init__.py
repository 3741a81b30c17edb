"""Simulation: floor plans, the laser ray caster and UTM-30LX model, walkers, IMU synthesis."""
