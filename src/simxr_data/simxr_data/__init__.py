"""Synthetic egocentric datasets: headset-camera renders of reference motions, as bags."""
