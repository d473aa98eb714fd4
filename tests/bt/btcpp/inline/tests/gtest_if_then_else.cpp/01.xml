    <root BTCPP_format="4">
       <BehaviorTree>
          <IfThenElse>
            <AlwaysSuccess/>  <!-- condition -->
            <TestA/>          <!-- then -->
            <TestB/>          <!-- else -->
          </IfThenElse>
       </BehaviorTree>
    </root>
