#!/usr/bin/python3
"""Old path of `tools/bpm analyse` (kept as a shim; see `tools/bpm analyse --help`)."""
import sys; from liggghts_bpm.cli import main; sys.exit(main(["analyse", *sys.argv[1:]])) if __name__ == "__main__" else None  # noqa: E401,E702
