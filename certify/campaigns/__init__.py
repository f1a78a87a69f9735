"""Property campaigns and parameter sweeps over generated scenarios."""
