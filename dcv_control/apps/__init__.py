"""dcv_control.apps: see docs/architecture.md."""
