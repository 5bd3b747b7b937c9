"""SNARE-format data: the real benchmark's files and SimSNARE, the simulator's twin."""
