"""The design model's terms of the cable in water: added mass and linearised drag.

Part of the one schema (:mod:`dcv_control.core.schema` splices these rows after the
``model.*`` rows of Table 1): the added-mass coefficients of the cable and the payload
(issue 23 item 4) and the drag linearised about a flow speed (``model.drag_speed``). Their
defaults are :class:`~dcv_control.core.model.PhysicalParameters`'; 0 keeps the paper's
model. The plants take these as every ``model.*`` value; the MoorDyn plant's own water
terms are ``hydro.*`` (:mod:`dcv_control.core.schema_plant`).
"""

from __future__ import annotations

__all__ = ["WATER_DESCRIBED"]

# name, unit, description, bounds, choices, tunable (as schema._DESCRIBED)
WATER_DESCRIBED: tuple[
    tuple[str, str, str, tuple[float, float] | None, tuple[str, ...] | None, tuple[str, ...]], ...
] = (
    (
        "model.added_mass",
        "-",
        "the cable's added-mass coefficient in the design model: lateral inertia rho + "
        "added_mass rho_s pi R_D^2 / 4 per length, tension unchanged (0 = the paper)",
        (0.0, 100.0),
        None,
        (),
    ),
    (
        "model.payload_added_mass",
        "-",
        "the payload's added-mass coefficient in the design model: lateral inertia ML + "
        "payload_added_mass rho_s pi/4 D_c^2 h_c, tension unchanged (0 = the paper)",
        (0.0, 100.0),
        None,
        (),
    ),
    (
        "model.drag_speed",
        "m/s",
        "relative flow speed about which the model linearises the quadratic drag: damping "
        "rho_s drag_cd R_D drag_speed per length added to d_c, rho_s payload_drag_cd D_c h_c "
        "drag_speed to d_L (0 = the paper: no drag)",
        (0.0, 10.0),
        None,
        (),
    ),
    (
        "model.drag_cd",
        "-",
        "the model's cable normal drag coefficient (model.drag_speed)",
        (0.0, 10.0),
        None,
        (),
    ),
    (
        "model.payload_drag_cd",
        "-",
        "the model's payload drag coefficient on D_c h_c (model.drag_speed)",
        (0.0, 10.0),
        None,
        (),
    ),
)
