"""Inertial orientation and navigation: FQA, complementary filter, gait, ZUPT. Pure."""
