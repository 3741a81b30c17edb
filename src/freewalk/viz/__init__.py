"""Plots (matplotlib, headless) and the Panda3D viewer."""
