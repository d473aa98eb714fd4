<?xml version="1.0" encoding="UTF-8"?>
<!--
  The main tree of Fig. 2 (Bernardo, Sousa, Goncalves): wait for a goal; wait for a
  valid plan, planning up to {planning_attempts} times; dispatch the plan's tree and
  monitor it every tick; replan up to {replanning_attempts} times; when the contextual
  level fails, run a system-level Global Recovery up to {global_recovery_attempts}
  times and start over; then abort: CallHelp and the robot NonCandidateForMission.
  The counts are blackboard entries set from the mission's PolicyConfigured event.
  Users may edit this file; nodes are those of orchestrator.mission.nodes.
-->
<root BTCPP_format="4" main_tree_to_execute="MainTree">
  <BehaviorTree ID="MainTree">
    <Sequence name="Mission">
      <WaitForGoal/>
      <Fallback name="RunOrAbort">
        <RecoveryNode name="GlobalRecoveryLoop" number_of_retries="{global_recovery_attempts}">
          <Sequence name="ContextualLevel">
            <Fallback name="WaitForValidPlan">
              <PlanValid/>
              <RetryUntilSuccessful name="PlanningAttempts" num_attempts="{planning_attempts}">
                <Planning/>
              </RetryUntilSuccessful>
            </Fallback>
            <RecoveryNode name="ReplanningLoop" number_of_retries="{replanning_attempts}">
              <ReactiveSequence name="Execution">
                <PlanMonitor/>
                <ExecutePlan/>
              </ReactiveSequence>
              <Replanning/>
            </RecoveryNode>
          </Sequence>
          <Sequence name="GlobalRecoveryARS">
            <RecoverableBySystem/>
            <GlobalRecovery/>
          </Sequence>
        </RecoveryNode>
        <AbortMission/>
      </Fallback>
      <MissionComplete/>
    </Sequence>
  </BehaviorTree>
</root>
