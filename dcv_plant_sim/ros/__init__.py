"""dcv_plant_sim.ros: see docs/architecture.md."""
