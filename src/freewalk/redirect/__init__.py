"""Redirected-walking controllers and resets (Ch. II-D, VI). Pure."""
