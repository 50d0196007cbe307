"""Perception: object poses from images (masks + the camera model + the table plane), and the
matching of current objects to imagined targets."""
