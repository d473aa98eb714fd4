# Case study 4.2 (PathPlanningProblem): while the robot drives to warehouse_1 the
# card-box wall beside its corridor is moved across it, so no path is left; the
# Cylinder of the new high-priority order waits in warehouse_2.
name: case_4_2
base: scenario.yaml

faults:
  - {at: 8.0, type: move_wall, wall: cardboard_warehouse_1, to: [7.2, 3.0, 8.8, 3.4]}

# The box order of 4.1 (LowPriority here: the new order comes first), then the HighPriority
# Cylinder order that arrives with the failure ("at the same time", Sec. 4.2): `on: failure`,
# `at` 0.1 s after the mission records it.
orders:
  - {at: 0, id: order_1, component_type: box, component: box_1, destination: workstation_1,
     priority: LowPriority, time_constraint: TightSchedule, robot: idmind}
  - {on: failure, at: 0.1, id: order_2, component_type: cylinder, destination: workstation_2,
     priority: HighPriority, time_constraint: TightSchedule, robot: idmind}
