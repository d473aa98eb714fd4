    <root BTCPP_format="4">
       <BehaviorTree>
          <IfThenElse>
            <AlwaysFailure/>  <!-- condition -->
            <TestA/>          <!-- then -->
          </IfThenElse>
       </BehaviorTree>
    </root>
