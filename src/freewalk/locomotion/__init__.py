"""The foot and head locomotion mapping (Ch. V). Pure."""
