"""Robot bridges behind the bus: worlds that reach real vehicles (VDA 5050 over MQTT)."""
