"""Readers and writers of data files: mu(I) friction data and DEM chute profiles."""
