#!/usr/bin/python3
"""Old path of `tools/bpm generate` (kept as a shim; see `tools/bpm generate --help`)."""
import sys; from liggghts_bpm.cli import main; sys.exit(main(["generate", *sys.argv[1:]])) if __name__ == "__main__" else None  # noqa: E401,E702
