# The generated warehouse (sim/warehouse.py), written by ops/tools/make_warehouse.py: do not edit by
# hand, run the tool. Rack banks with aisles, pick faces (warehouse), drop stations (workstation),
# a dock a robot in the west bay, an operator at every pick and drop location.
name: warehouse
map: map.yaml
duration: 28800
pose_period: 1.0

locations:
  dock_1: {kind: dock, pose: [1.5, 2.5, 0.0]}
  dock_2: {kind: dock, pose: [1.5, 4.9, 0.0]}
  dock_3: {kind: dock, pose: [1.5, 7.3, 0.0]}
  dock_4: {kind: dock, pose: [1.5, 9.7, 0.0]}
  dock_5: {kind: dock, pose: [1.5, 12.1, 0.0]}
  dock_6: {kind: dock, pose: [1.5, 14.5, 0.0]}
  dock_7: {kind: dock, pose: [1.5, 16.9, 0.0]}
  dock_8: {kind: dock, pose: [1.5, 19.3, 0.0]}
  dock_9: {kind: dock, pose: [1.5, 21.7, 0.0]}
  dock_10: {kind: dock, pose: [1.5, 24.099999999999998, 0.0]}
  dock_11: {kind: dock, pose: [3.9, 2.5, 0.0]}
  dock_12: {kind: dock, pose: [3.9, 4.9, 0.0]}
  dock_13: {kind: dock, pose: [3.9, 7.3, 0.0]}
  dock_14: {kind: dock, pose: [3.9, 9.7, 0.0]}
  dock_15: {kind: dock, pose: [3.9, 12.1, 0.0]}
  dock_16: {kind: dock, pose: [3.9, 14.5, 0.0]}
  dock_17: {kind: dock, pose: [3.9, 16.9, 0.0]}
  dock_18: {kind: dock, pose: [3.9, 19.3, 0.0]}
  dock_19: {kind: dock, pose: [3.9, 21.7, 0.0]}
  dock_20: {kind: dock, pose: [3.9, 24.099999999999998, 0.0]}
  pick_1_1w: {kind: warehouse, pose: [16.8, 9.0, 1.5708]}
  pick_1_1e: {kind: warehouse, pose: [18.2, 12.0, 1.5708]}
  pick_1_2w: {kind: warehouse, pose: [16.8, 19.0, 1.5708]}
  pick_1_2e: {kind: warehouse, pose: [18.2, 22.0, 1.5708]}
  pick_2_1w: {kind: warehouse, pose: [20.8, 9.0, 1.5708]}
  pick_2_1e: {kind: warehouse, pose: [22.2, 12.0, 1.5708]}
  pick_2_2w: {kind: warehouse, pose: [20.8, 19.0, 1.5708]}
  pick_2_2e: {kind: warehouse, pose: [22.2, 22.0, 1.5708]}
  pick_3_1w: {kind: warehouse, pose: [24.8, 9.0, 1.5708]}
  pick_3_1e: {kind: warehouse, pose: [26.2, 12.0, 1.5708]}
  pick_3_2w: {kind: warehouse, pose: [24.8, 19.0, 1.5708]}
  pick_3_2e: {kind: warehouse, pose: [26.2, 22.0, 1.5708]}
  pick_4_1w: {kind: warehouse, pose: [28.8, 9.0, 1.5708]}
  pick_4_1e: {kind: warehouse, pose: [30.2, 12.0, 1.5708]}
  pick_4_2w: {kind: warehouse, pose: [28.8, 19.0, 1.5708]}
  pick_4_2e: {kind: warehouse, pose: [30.2, 22.0, 1.5708]}
  pick_5_1w: {kind: warehouse, pose: [32.8, 9.0, 1.5708]}
  pick_5_1e: {kind: warehouse, pose: [34.2, 12.0, 1.5708]}
  pick_5_2w: {kind: warehouse, pose: [32.8, 19.0, 1.5708]}
  pick_5_2e: {kind: warehouse, pose: [34.2, 22.0, 1.5708]}
  pick_6_1w: {kind: warehouse, pose: [36.8, 9.0, 1.5708]}
  pick_6_1e: {kind: warehouse, pose: [38.2, 12.0, 1.5708]}
  pick_6_2w: {kind: warehouse, pose: [36.8, 19.0, 1.5708]}
  pick_6_2e: {kind: warehouse, pose: [38.2, 22.0, 1.5708]}
  pick_7_1w: {kind: warehouse, pose: [40.8, 9.0, 1.5708]}
  pick_7_1e: {kind: warehouse, pose: [42.2, 12.0, 1.5708]}
  pick_7_2w: {kind: warehouse, pose: [40.8, 19.0, 1.5708]}
  pick_7_2e: {kind: warehouse, pose: [42.2, 22.0, 1.5708]}
  pick_8_1w: {kind: warehouse, pose: [44.8, 9.0, 1.5708]}
  pick_8_1e: {kind: warehouse, pose: [46.2, 12.0, 1.5708]}
  pick_8_2w: {kind: warehouse, pose: [44.8, 19.0, 1.5708]}
  pick_8_2e: {kind: warehouse, pose: [46.2, 22.0, 1.5708]}
  pick_9_1w: {kind: warehouse, pose: [48.8, 9.0, 1.5708]}
  pick_9_1e: {kind: warehouse, pose: [50.2, 12.0, 1.5708]}
  pick_9_2w: {kind: warehouse, pose: [48.8, 19.0, 1.5708]}
  pick_9_2e: {kind: warehouse, pose: [50.2, 22.0, 1.5708]}
  drop_s1: {kind: workstation, pose: [16.0, 3.0, -1.5708]}
  drop_n1: {kind: workstation, pose: [16.0, 27.0, 1.5708]}
  drop_s2: {kind: workstation, pose: [19.0, 3.0, -1.5708]}
  drop_n2: {kind: workstation, pose: [19.0, 27.0, 1.5708]}
  drop_s3: {kind: workstation, pose: [22.0, 3.0, -1.5708]}
  drop_n3: {kind: workstation, pose: [22.0, 27.0, 1.5708]}
  drop_s4: {kind: workstation, pose: [25.0, 3.0, -1.5708]}
  drop_n4: {kind: workstation, pose: [25.0, 27.0, 1.5708]}
  drop_s5: {kind: workstation, pose: [28.0, 3.0, -1.5708]}
  drop_n5: {kind: workstation, pose: [28.0, 27.0, 1.5708]}
  drop_s6: {kind: workstation, pose: [31.0, 3.0, -1.5708]}
  drop_n6: {kind: workstation, pose: [31.0, 27.0, 1.5708]}
  drop_s7: {kind: workstation, pose: [34.0, 3.0, -1.5708]}
  drop_n7: {kind: workstation, pose: [34.0, 27.0, 1.5708]}
  drop_s8: {kind: workstation, pose: [37.0, 3.0, -1.5708]}
  drop_n8: {kind: workstation, pose: [37.0, 27.0, 1.5708]}
  drop_s9: {kind: workstation, pose: [40.0, 3.0, -1.5708]}
  drop_n9: {kind: workstation, pose: [40.0, 27.0, 1.5708]}
  drop_s10: {kind: workstation, pose: [43.0, 3.0, -1.5708]}
  drop_n10: {kind: workstation, pose: [43.0, 27.0, 1.5708]}
  drop_s11: {kind: workstation, pose: [46.0, 3.0, -1.5708]}
  drop_n11: {kind: workstation, pose: [46.0, 27.0, 1.5708]}

robots:
  - {name: amr_01, start: dock_1}
  - {name: amr_02, start: dock_2}
  - {name: amr_03, start: dock_3}
  - {name: amr_04, start: dock_4}
  - {name: amr_05, start: dock_5}
  - {name: amr_06, start: dock_6}
  - {name: amr_07, start: dock_7}
  - {name: amr_08, start: dock_8}
  - {name: amr_09, start: dock_9}
  - {name: amr_10, start: dock_10}
  - {name: amr_11, start: dock_11}
  - {name: amr_12, start: dock_12}
  - {name: amr_13, start: dock_13}
  - {name: amr_14, start: dock_14}
  - {name: amr_15, start: dock_15}
  - {name: amr_16, start: dock_16}
  - {name: amr_17, start: dock_17}
  - {name: amr_18, start: dock_18}
  - {name: amr_19, start: dock_19}
  - {name: amr_20, start: dock_20}

operators:
  - {name: operator_pick_1_1w, location: pick_1_1w, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_1_1e, location: pick_1_1e, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_1_2w, location: pick_1_2w, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_1_2e, location: pick_1_2e, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_2_1w, location: pick_2_1w, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_2_1e, location: pick_2_1e, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_2_2w, location: pick_2_2w, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_2_2e, location: pick_2_2e, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_3_1w, location: pick_3_1w, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_3_1e, location: pick_3_1e, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_3_2w, location: pick_3_2w, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_3_2e, location: pick_3_2e, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_4_1w, location: pick_4_1w, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_4_1e, location: pick_4_1e, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_4_2w, location: pick_4_2w, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_4_2e, location: pick_4_2e, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_5_1w, location: pick_5_1w, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_5_1e, location: pick_5_1e, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_5_2w, location: pick_5_2w, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_5_2e, location: pick_5_2e, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_6_1w, location: pick_6_1w, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_6_1e, location: pick_6_1e, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_6_2w, location: pick_6_2w, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_6_2e, location: pick_6_2e, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_7_1w, location: pick_7_1w, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_7_1e, location: pick_7_1e, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_7_2w, location: pick_7_2w, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_7_2e, location: pick_7_2e, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_8_1w, location: pick_8_1w, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_8_1e, location: pick_8_1e, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_8_2w, location: pick_8_2w, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_8_2e, location: pick_8_2e, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_9_1w, location: pick_9_1w, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_9_1e, location: pick_9_1e, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_9_2w, location: pick_9_2w, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_pick_9_2e, location: pick_9_2e, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_drop_s1, location: drop_s1, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_drop_n1, location: drop_n1, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_drop_s2, location: drop_s2, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_drop_n2, location: drop_n2, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_drop_s3, location: drop_s3, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_drop_n3, location: drop_n3, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_drop_s4, location: drop_s4, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_drop_n4, location: drop_n4, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_drop_s5, location: drop_s5, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_drop_n5, location: drop_n5, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_drop_s6, location: drop_s6, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_drop_n6, location: drop_n6, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_drop_s7, location: drop_s7, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_drop_n7, location: drop_n7, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_drop_s8, location: drop_s8, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_drop_n8, location: drop_n8, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_drop_s9, location: drop_s9, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_drop_n9, location: drop_n9, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_drop_s10, location: drop_s10, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_drop_n10, location: drop_n10, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_drop_s11, location: drop_s11, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}
  - {name: operator_drop_n11, location: drop_n11, load_time: [10.0, 30.0], unload_time: [10.0, 30.0]}

inventory:
  pick_1_1w:
    - {type: box, count: 20, names: "box_pick_1_1w_{n:02d}"}
  pick_1_1e:
    - {type: box, count: 20, names: "box_pick_1_1e_{n:02d}"}
  pick_1_2w:
    - {type: box, count: 20, names: "box_pick_1_2w_{n:02d}"}
  pick_1_2e:
    - {type: box, count: 20, names: "box_pick_1_2e_{n:02d}"}
  pick_2_1w:
    - {type: box, count: 20, names: "box_pick_2_1w_{n:02d}"}
  pick_2_1e:
    - {type: box, count: 20, names: "box_pick_2_1e_{n:02d}"}
  pick_2_2w:
    - {type: box, count: 20, names: "box_pick_2_2w_{n:02d}"}
  pick_2_2e:
    - {type: box, count: 20, names: "box_pick_2_2e_{n:02d}"}
  pick_3_1w:
    - {type: box, count: 20, names: "box_pick_3_1w_{n:02d}"}
  pick_3_1e:
    - {type: box, count: 20, names: "box_pick_3_1e_{n:02d}"}
  pick_3_2w:
    - {type: box, count: 20, names: "box_pick_3_2w_{n:02d}"}
  pick_3_2e:
    - {type: box, count: 20, names: "box_pick_3_2e_{n:02d}"}
  pick_4_1w:
    - {type: box, count: 20, names: "box_pick_4_1w_{n:02d}"}
  pick_4_1e:
    - {type: box, count: 20, names: "box_pick_4_1e_{n:02d}"}
  pick_4_2w:
    - {type: box, count: 20, names: "box_pick_4_2w_{n:02d}"}
  pick_4_2e:
    - {type: box, count: 20, names: "box_pick_4_2e_{n:02d}"}
  pick_5_1w:
    - {type: box, count: 20, names: "box_pick_5_1w_{n:02d}"}
  pick_5_1e:
    - {type: box, count: 20, names: "box_pick_5_1e_{n:02d}"}
  pick_5_2w:
    - {type: box, count: 20, names: "box_pick_5_2w_{n:02d}"}
  pick_5_2e:
    - {type: box, count: 20, names: "box_pick_5_2e_{n:02d}"}
  pick_6_1w:
    - {type: box, count: 20, names: "box_pick_6_1w_{n:02d}"}
  pick_6_1e:
    - {type: box, count: 20, names: "box_pick_6_1e_{n:02d}"}
  pick_6_2w:
    - {type: box, count: 20, names: "box_pick_6_2w_{n:02d}"}
  pick_6_2e:
    - {type: box, count: 20, names: "box_pick_6_2e_{n:02d}"}
  pick_7_1w:
    - {type: box, count: 20, names: "box_pick_7_1w_{n:02d}"}
  pick_7_1e:
    - {type: box, count: 20, names: "box_pick_7_1e_{n:02d}"}
  pick_7_2w:
    - {type: box, count: 20, names: "box_pick_7_2w_{n:02d}"}
  pick_7_2e:
    - {type: box, count: 20, names: "box_pick_7_2e_{n:02d}"}
  pick_8_1w:
    - {type: box, count: 20, names: "box_pick_8_1w_{n:02d}"}
  pick_8_1e:
    - {type: box, count: 20, names: "box_pick_8_1e_{n:02d}"}
  pick_8_2w:
    - {type: box, count: 20, names: "box_pick_8_2w_{n:02d}"}
  pick_8_2e:
    - {type: box, count: 20, names: "box_pick_8_2e_{n:02d}"}
  pick_9_1w:
    - {type: box, count: 20, names: "box_pick_9_1w_{n:02d}"}
  pick_9_1e:
    - {type: box, count: 20, names: "box_pick_9_1e_{n:02d}"}
  pick_9_2w:
    - {type: box, count: 20, names: "box_pick_9_2w_{n:02d}"}
  pick_9_2e:
    - {type: box, count: 20, names: "box_pick_9_2e_{n:02d}"}
