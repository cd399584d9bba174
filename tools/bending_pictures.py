#!/usr/bin/python3
"""Old path of `tools/bpm pictures` (kept as a shim; see `tools/bpm pictures --help`)."""
import sys; from liggghts_bpm.cli import main; sys.exit(main(["pictures", *sys.argv[1:]])) if __name__ == "__main__" else None  # noqa: E401,E702
