"""Real road maps: OpenStreetMap import, the local metric frame, ground-point choice, roads files."""
