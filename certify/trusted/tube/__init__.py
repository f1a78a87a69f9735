"""The centralised tube scheme's exact model (Φ, tightening, terminal conditions, the
initial problem) and the checker's rules for its certificates.  Imports the core and
common rooms only."""
