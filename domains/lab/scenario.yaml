# The lab of Fig. 11 (paper-notes "Lab of Fig. 11"): one robot, two warehouses,
# three workstations, operators at each, and the nominal mission of Fig. 6.
# Poses are [x, y, theta] in metres and radians in the frame of map.yaml.
name: lab
map: map.yaml
duration: 900
pose_period: 0.5

locations:
  dock: {kind: dock, pose: [0.0, 0.0, 3.1416]}
  warehouse_1: {kind: warehouse, pose: [8.0, 6.0, 1.5708]}
  warehouse_2: {kind: warehouse, pose: [8.0, -6.0, -1.5708]}
  workstation_1: {kind: workstation, pose: [2.0, 8.0, 1.5708]}
  workstation_2: {kind: workstation, pose: [4.0, 3.0, -1.5708]}
  workstation_3: {kind: workstation, pose: [12.0, 2.0, 0.0]}

# The only way into the warehouse_1 bay; `close_corridor` fills it.
corridors:
  corridor_warehouse_1: {rect: [7.2, 2.8, 8.8, 4.0]}

# Card-box walls near warehouse_1 (case 4.2 moves one into the corridor).
walls:
  cardboard_warehouse_1: {rect: [9.4, 2.4, 10.8, 2.8]}

robots:
  - {name: idmind, start: dock}

operators:
  - {name: operator_warehouse_1, location: warehouse_1}
  - {name: operator_warehouse_2, location: warehouse_2}
  - {name: operator_workstation_1, location: workstation_1}
  - {name: operator_workstation_2, location: workstation_2}
  - {name: operator_workstation_3, location: workstation_3}

# Component counts of Table 3 at the workstations, named as in world.ttl; box_1 where
# the order expects it.
inventory:
  warehouse_1:
    - {id: box_1, type: box}
  warehouse_2:
    - {type: cylinder, count: 5, names: "cylinder_{n}"}
  workstation_1:
    - {type: box, count: 5, names: "box_ws1_{n:02d}"}
  workstation_2:
    - {type: box, count: 15, names: "box_ws2_{n:02d}"}
  workstation_3:
    - {type: box, count: 10, names: "box_ws3_{n:02d}"}

# The plan of Fig. 6, run by `amrorch sim run lab`.
scripts:
  idmind:
    - {action: undock}
    - {action: move_base, source: dock, destination: warehouse_1}
    - {action: wait_until_loading, l: warehouse_1, o: box_1}
    - {action: move_base, source: warehouse_1, destination: workstation_1}
    - {action: wait_until_unload, l: workstation_1, o: box_1}
    - {action: move_base, source: workstation_1, destination: dock}
    - {action: dock}
