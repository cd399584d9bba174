"""The one place the gap diagnosis imports the rest of the liggghts_bpm package (generator, static
solver, bond law, beam-theory reductions): the names the gap modules use, in one list."""
from __future__ import annotations

from .. import beam_theory as _theory
from .. import bondlaw as _law
from .. import generator as _gen
from .. import model as _model
from .. import params as _params
from .. import static as _static
from .. import strength as _strength
from .. import triangular as _triangular

REPO_ROOT = _params.ROOT
INPUTS = _params.INPUTS

# the seed paper's Table 1 beam and test (support span, width, height, roller speed, roller radius): EXP.csv's
# default specimen
TABLE1 = _params.TABLE1
# the fit window of a load-deflection curve: fractions of its peak load
FIT_WINDOW = _params.FIT_WINDOW
# the default roller travel, as a fraction of the support span
TRAVEL_OVER_SPAN = _params.TRAVEL_OVER_SPAN
# a beam scale as (sx, sy, sz)
scale3 = _params.scale3

# generator
load_params = _gen.load_params
generate = _gen.generate
candidate_pairs = _gen.candidate_pairs
select_bonds = _gen.select_bonds
psd_number_shares = _gen.psd_number_shares
psd_moments = _gen.psd_moments

# static solver
bond_blocks = _law.bond_blocks
assemble_blocks = _static.assemble_blocks
bond_geometry = _law.bond_geometry
skew = _law.skew
roller_geometry = _static.roller_geometry
roller_anchors = _static.roller_anchors
section_members = _static.section_members
hertz_coefficient = _static.hertz_coefficient
HertzSupports = _static.HertzSupports
modulus_from_load_points = _theory.modulus_from_load_points
# the static solves' compiled part (its source keys the cache like the modules do)
STATIC_KERNEL_SOURCE = _triangular.SOURCE

# static strength path (sequentially linear analysis) on the rollers of a four-point bending test
network_strength = _strength.network_strength
Rollers = _model.Rollers
bond_loads = _strength.bond_loads
breakage_stresses = _strength.breakage_stresses

# beam theory (eq. 6 reductions)
fit_range = _theory.fit_range
