"""The distributed scheme's exact models (the thesis' variant and the corrected one) and
the checker's rules for their certificates.  Imports the core and common rooms only."""
