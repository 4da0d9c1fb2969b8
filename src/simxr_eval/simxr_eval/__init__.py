"""Evaluation of the avatar with the SimXR paper metrics."""
