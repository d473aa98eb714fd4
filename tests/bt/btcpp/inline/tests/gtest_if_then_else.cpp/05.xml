    <root BTCPP_format="4">
       <BehaviorTree>
          <IfThenElse>
            <AlwaysFailure/>  <!-- condition -->
            <TestA/>          <!-- then -->
            <AlwaysFailure/>  <!-- else -->
          </IfThenElse>
       </BehaviorTree>
    </root>
