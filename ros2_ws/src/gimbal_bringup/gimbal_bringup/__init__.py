"""Bring-up of the gimbal servo stack: the composed (one-process) form of its nodes."""
