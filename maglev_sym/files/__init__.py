"""Files: every output written to a temporary name and renamed, output paths checked before
a long run, SIGTERM stopping a run as cleanly as Ctrl-C (the lowest layer: anything that
writes a file uses it)."""
