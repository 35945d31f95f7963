"""granscalp: DEM campaigns on the effect of the particle size distribution on shear strength."""

__version__ = "0.1.0"
