"""The plans of the paper's figures, as (action, args...) in PDDL parameter order."""

from __future__ import annotations

FIG_6 = (
    ("undock", "idmind"),
    ("move_base", "dock", "warehouse_1", "idmind"),
    ("wait_until_loading", "warehouse_1", "box_1", "idmind"),
    ("move_base", "warehouse_1", "workstation_1", "idmind"),
    ("wait_until_unload", "workstation_1", "box_1", "idmind"),
    ("dock", "idmind"),
)
FIG_15 = (
    ("undock", "idmind"),
    ("move_base", "dock", "workstation_2", "idmind"),
    ("wait_until_loading", "workstation_2", "box_ws2_01", "idmind"),
    ("move_base", "workstation_2", "workstation_1", "idmind"),
    ("wait_until_unload", "workstation_1", "box_ws2_01", "idmind"),
    ("dock", "idmind"),
)
#: Fig. 16 as the mission replans it, from where the blocked robot stands.
FIG_16 = (
    ("move_base", "idmind_pose", "warehouse_2", "idmind"),
    ("wait_until_loading", "warehouse_2", "cylinder_1", "idmind"),
    ("move_base", "warehouse_2", "workstation_2", "idmind"),
    ("wait_until_unload", "workstation_2", "cylinder_1", "idmind"),
    ("wait_until_loading", "workstation_2", "box_ws2_01", "idmind"),
    ("move_base", "workstation_2", "workstation_1", "idmind"),
    ("wait_until_unload", "workstation_1", "box_ws2_01", "idmind"),
    ("dock", "idmind"),
)
