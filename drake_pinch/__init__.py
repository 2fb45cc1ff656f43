"""drake_pinch: stable pinching with rolling soft tips (Psomopoulou et al., Robotica 2018)."""

__version__ = "0.1.0"
