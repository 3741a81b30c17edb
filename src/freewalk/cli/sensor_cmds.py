"""Commands of this part (being written)."""
