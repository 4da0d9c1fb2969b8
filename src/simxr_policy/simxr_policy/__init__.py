"""The motion imitator (teacher) and the SimXR policy (student), training and inference."""
