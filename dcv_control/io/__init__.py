"""dcv_control.io: see docs/architecture.md."""
