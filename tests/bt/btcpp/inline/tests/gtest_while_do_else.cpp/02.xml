    <root BTCPP_format="4">
       <BehaviorTree>
          <WhileDoElse>
            <AlwaysFailure/>  <!-- condition -->
            <TestA/>          <!-- do -->
            <TestB/>          <!-- else -->
          </WhileDoElse>
       </BehaviorTree>
    </root>
