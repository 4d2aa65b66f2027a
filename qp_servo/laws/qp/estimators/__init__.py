"""How the QP law estimates the target's own motion: one filter per module."""
