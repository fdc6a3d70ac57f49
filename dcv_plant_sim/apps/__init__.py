"""dcv_plant_sim.apps: see docs/architecture.md."""
