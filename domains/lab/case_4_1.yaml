# Case study 4.1 (ObjectNotFound): the order expects box_1 at warehouse_1, but it is
# not there; boxes exist at the workstations in the counts of Table 3.
name: case_4_1
base: scenario.yaml

catalogue:
  box_1: box

inventory:
  warehouse_2:
    - {type: cylinder, count: 5, names: "cylinder_{n}"}
  workstation_1:
    - {type: box, count: 5, names: "box_ws1_{n:02d}"}
  workstation_2:
    - {type: box, count: 15, names: "box_ws2_{n:02d}"}
  workstation_3:
    - {type: box, count: 10, names: "box_ws3_{n:02d}"}

# The order of the case study, for the orchestrator (GoalAccepted.orders).
orders:
  - {at: 0, id: order_1, component_type: box, component: box_1, destination: workstation_1,
     priority: HighPriority, time_constraint: TightSchedule, robot: idmind}
