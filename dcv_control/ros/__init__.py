"""dcv_control.ros: see docs/architecture.md."""
