"""dcv_plant_sim.core: see docs/architecture.md."""
