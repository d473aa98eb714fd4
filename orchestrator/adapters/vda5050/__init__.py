"""VDA 5050 2.x: message models checked against the official schemas, the topic layout, the bridge
(master control) and the simulator playing vehicles."""
