"""LittleDog bounding (thesis ch. 6): hybrid contact dynamics, motion primitives, terrain and its collision."""
