"""The one place the gap diagnosis imports existing project code.

Before the package merge the old scripts are importable with tools/ on sys.path; after it they are
liggghts_bpm.generator / .static / .beam_theory (same function names, /work/notes/pkg_contract.md).
The integrator re-points the imports below and nothing else.
"""
from __future__ import annotations

import sys
from pathlib import Path

_TOOLS = Path(__file__).resolve().parents[2]          # tools/
if str(_TOOLS) not in sys.path:
    sys.path.insert(0, str(_TOOLS))

try:                                                    # after the merge
    from liggghts_bpm import generator as _gen          # type: ignore
    from liggghts_bpm import static as _static          # type: ignore
    from liggghts_bpm import beam_theory as _theory     # type: ignore
except ImportError:                                     # before it: the old scripts
    import generate_beam as _gen                        # noqa: E402
    import static_beam as _static                       # noqa: E402
    import analyse_bending as _theory                   # noqa: E402

REPO_ROOT = _TOOLS.parent
INPUTS = REPO_ROOT / "inputs"

# generator
load_params = _gen.load_params
generate = _gen.generate
candidate_pairs = _gen.candidate_pairs
psd_number_shares = _gen.psd_number_shares
psd_moments = _gen.psd_moments

# static solver
bond_blocks = _static.bond_blocks
bond_geometry = _static.bond_geometry
skew = _static.skew
roller_geometry = _static.roller_geometry
section_members = _static.section_members
hertz_coefficient = _static.hertz_coefficient
HertzSupports = _static.HertzSupports
modulus_from_load_points = _static.modulus_from_load_points

# beam theory (eq. 6 reductions)
fit_range = _theory.fit_range
