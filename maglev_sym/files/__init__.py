"""files: see docs/ARCHITECTURE.md."""
