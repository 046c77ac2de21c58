"""Depth-resolved flows: steady and transient inclined plane and plane shear."""
