"""liggghts-bpm's Python side: parameters (inputs/*.json), the bond law's
linearisation, LIGGGHTS I/O, beam theory, the beam generator, the static
solver, the DEM launcher, four-point bending, pictures, the paper study and
the lattice-bar example. The command line is `tools/bpm` (liggghts_bpm.cli)."""
