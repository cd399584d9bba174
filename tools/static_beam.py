#!/usr/bin/python3
"""Old path of `tools/bpm static` (kept as a shim; see `tools/bpm static --help`)."""
import sys; from liggghts_bpm.cli import main; sys.exit(main(["static", *sys.argv[1:]])) if __name__ == "__main__" else None  # noqa: E401,E702
