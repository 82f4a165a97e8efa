"""maizedem Python side: drives the MaizeLab FMU with fmpy (no physics here)."""
