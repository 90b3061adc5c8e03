"""Legged locomotion: the quadruped crawl with ZMP checks (thesis ch. 3) and LittleDog bounding (ch. 6)."""
