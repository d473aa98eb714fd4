    <root BTCPP_format="4">
       <BehaviorTree>
          <WhileDoElse>
            <AlwaysFailure/>  <!-- condition -->
            <TestA/>          <!-- do -->
            <AlwaysFailure/>  <!-- else -->
          </WhileDoElse>
       </BehaviorTree>
    </root>
