"""Old import name of liggghts_bpm.musen_reference."""
from liggghts_bpm.musen_reference import *  # noqa: F401,F403
