"""Laser scan matching, line maps, SLAM, map building and localisation (Ch. III-IV). Pure."""
