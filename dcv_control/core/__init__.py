"""dcv_control.core: see docs/architecture.md."""
