"""Replay of the event log: verify that current code re-derives every recorded decision, and what-if runs.

`verify(store, mission_id=None)` -> [ReplayReport] (first Divergence, if any);
`what_if(store, mission_id, policy, from_position)` -> WhatIfReport;
`load_policy_file(path, base)` -> PolicyConfigured. CLI: `amrorch replay`. Built on the
runtime: verify is the fold a worker takes a mission over with (`orchestrator.runtime.fold`),
what-if the lockstep loop on a scratch log.
"""

from orchestrator.replay.verify import Divergence, ReplayReport, verify
from orchestrator.replay.whatif import WhatIfReport, load_policy_file, what_if

__all__ = ["Divergence", "ReplayReport", "WhatIfReport", "load_policy_file", "verify", "what_if"]
