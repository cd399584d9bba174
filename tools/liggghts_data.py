"""Old import name of liggghts_bpm.io (data files, dumps, logs)."""
from liggghts_bpm.io import *  # noqa: F401,F403
