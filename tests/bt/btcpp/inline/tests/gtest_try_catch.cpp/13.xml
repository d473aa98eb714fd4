    <root BTCPP_format="4">
       <BehaviorTree>
          <TryCatch catch_on_halt="true">
            <AlwaysFailure/>  <!-- try fails immediately -->
            <RunningCatch/>   <!-- catch returns RUNNING -->
          </TryCatch>
       </BehaviorTree>
    </root>
