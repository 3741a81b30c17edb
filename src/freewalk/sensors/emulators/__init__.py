"""Protocol emulators on pseudo-terminals: a Hokuyo (SCIP 2.0) and a MicroStrain 3DM-GX3-25."""
