    <root BTCPP_format="4">
       <BehaviorTree>
          <WhileDoElse>
            <ToggleCondition2/>
            <TestA/>
            <TestB/>
          </WhileDoElse>
       </BehaviorTree>
    </root>
