"""granflow: from a single grain on a bumpy line to granular rheology and flows."""
