"""Headset ingestion, calibration, bag playback and recording."""
