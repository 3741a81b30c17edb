"""The integrated per-frame session loop, pose streams, recording and replay (Ch. VI-C)."""
