    <root BTCPP_format="4">
       <BehaviorTree>
          <TryCatch>
            <AlwaysFailure/>       <!-- try fails -->
            <RunningThenFailure/>  <!-- catch: RUNNING first, then FAILURE -->
          </TryCatch>
       </BehaviorTree>
    </root>
