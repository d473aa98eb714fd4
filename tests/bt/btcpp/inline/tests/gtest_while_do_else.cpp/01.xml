    <root BTCPP_format="4">
       <BehaviorTree>
          <WhileDoElse>
            <AlwaysSuccess/>  <!-- condition -->
            <TestA/>          <!-- do -->
            <TestB/>          <!-- else -->
          </WhileDoElse>
       </BehaviorTree>
    </root>
