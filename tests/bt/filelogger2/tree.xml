<root BTCPP_format="4" main_tree_to_execute="MainTree">
  <BehaviorTree ID="MainTree">
    <Sequence name="Mission">
      <Script code="tries := 0; label := 'a&amp;b'"/>
      <Fallback>
        <PlanFeasible _skipIf="tries &gt; 2 &amp;&amp; label != 'x'"/>
        <RetryUntilSuccessful num_attempts="3">
          <Planning/>
        </RetryUntilSuccessful>
      </Fallback>
      <RecoveryNode number_of_retries="{replans}">
        <SubTree ID="Execute" goal="{goal}"/>
        <Sleep msec="100" _post="tries += 1"/>
      </RecoveryNode>
      <Parallel success_count="1">
        <Timeout msec="500"><AlwaysSuccess/></Timeout>
        <RunOnce><AlwaysFailure/></RunOnce>
      </Parallel>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Execute">
    <ReactiveSequence>
      <PlanFeasible name="still feasible/now"/>
      <move_base destination="{goal}" _onSuccess="@tries += 1" _failureIf="@tries &lt; 0"/>
      <SubTree ID="Dock" name="dock_at_end" _autoremap="true"/>
    </ReactiveSequence>
  </BehaviorTree>
  <BehaviorTree ID="Dock">
    <Switch2 variable="{goal}" case_1="dock" case_2="home">
      <AlwaysSuccess/><AlwaysFailure/><Delay delay_msec="10"><AlwaysSuccess/></Delay>
    </Switch2>
  </BehaviorTree>
</root>
