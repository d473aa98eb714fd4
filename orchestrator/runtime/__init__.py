"""The runtime: one world per fleet, one clock, missions and robots talking through the log.

`bus` (a mission's robot seen through the log), `world_host` (the simulator behind the log),
`driver` (one mission ticked against the log), `lockstep` (the deterministic loop of both),
`worker` (leases, pacing, takeover). DESIGN.md, "Runtime".
"""
