"""The MuJoCo simulation of the paper's closed loop (MODEL.md §9–10)."""
