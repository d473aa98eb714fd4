    <root BTCPP_format="4">
       <BehaviorTree>
          <WhileDoElse>
            <ToggleCondition/>
            <TestA/>
            <TestB/>
          </WhileDoElse>
       </BehaviorTree>
    </root>
